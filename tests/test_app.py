"""The page's writes without a browser (calligraphy.app.request, .settings): write.py's config and
refusals, a folder per request, the page's command line.  The page in Chromium: tests/test_page.py."""

import json
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from calligraphy.app.request import Requests
from calligraphy.app.settings import BUILT_IN, write_config
from calligraphy.config.compose import compose_config
from calligraphy.writing.refusal import refusal

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def requests(tmp_path):
    return Requests(write_config(["device=cpu", "gif_fps=5"]), tmp_path)


def test_a_request_s_config_is_the_one_write_py_composes(requests, tmp_path):
    """The page sets its inputs on write.py's composed config: the same config as write.py's overrides give."""
    out = tmp_path / "o"
    page = requests.config(out, image="yong.png", character="永", method="refine", font_index=2)
    cli = compose_config(
        ["device=cpu", "gif_fps=5", "image=yong.png", "character='永'", "method=refine", "font_index=2", f"out={out}"],
        name="write",
    )
    assert page == cli
    with pytest.raises(KeyError, match="resolution"):  # a setting of the page's start, not of a request
        requests.config(out, resolution=256)


def test_refusals_are_write_py_s_lines_and_write_nothing(requests, tmp_path):
    bad = tmp_path / "stroke.gif"
    bad.write_bytes(b"GIF89a")
    outcome = requests.write(image=bad, method="fit")
    assert outcome.error == f"error: {refusal(requests.config(tmp_path / 'x', image=str(bad), method='fit'))}"
    assert "is not an image file" in outcome.error and not outcome.files and not outcome.results
    outcome = requests.write(
        image=tmp_path / "none.png", method="policy", writer=BUILT_IN
    )  # the shipped writer needs no run
    assert "checkpoint" not in outcome.error and "none.png" in outcome.error
    outcome = requests.write(character="永字", method="oracle")  # the writer's own refusal (WriteError)
    assert outcome.error == "error: character must be one character, got '永字' (several: text=...)"
    assert not any(tmp_path.glob("write-*/out"))


def test_requests_side_by_side_write_each_into_a_folder_of_its_own(requests):
    outcomes = {}

    def ask(character):
        outcomes[character] = requests.write(character=character, method="oracle")

    threads = [threading.Thread(target=ask, args=(c,)) for c in "丁八"]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    folders = set()
    for character, outcome in outcomes.items():
        assert outcome.error is None and [r["character"] for r in outcome.results] == [character]
        names = sorted(p.name for p in outcome.files)
        assert names == ["joints.csv", "preview.png", "waypoints.json", "writing.gif"]
        record = json.loads(next(p for p in outcome.files if p.name == "waypoints.json").read_text())
        assert record["character"] == character
        folders.add(outcome.files[0].parent)
        assert outcome.previews and outcome.animations
    assert len(folders) == 2


def test_a_text_s_files_are_named_for_their_character(requests):
    outcome = requests.write(text="丁八", method="oracle")
    assert outcome.error is None and [r["character"] for r in outcome.results] == ["丁", "八"]
    names = sorted(p.name for p in outcome.files)
    assert names[:4] == ["01_丁_joints.csv", "01_丁_preview.png", "01_丁_waypoints.json", "01_丁_writing.gif"]
    assert len(names) == 8 and all(p.read_bytes() for p in outcome.files)
    assert len(outcome.previews) == len(outcome.animations) == 2


@pytest.mark.parametrize(
    "args, message",
    [
        (["image=x.png"], "error: image= is given on the page for each write, not when it starts"),
        (["nosuch=1"], "error: Could not override 'nosuch'. (the keys and values are conf/write.yaml's)"),
        (["--run", "/nowhere"], "error: /nowhere does not exist (expected a run folder of train.py)"),
        (["--port", "0"], "error: --port must be 1..65535, got 0"),
    ],
)
def test_the_page_s_command_line_refuses_in_one_line(args, message):
    res = subprocess.run(
        [sys.executable, "-m", "calligraphy.app", *args], cwd=ROOT, capture_output=True, text=True, timeout=120
    )
    assert res.returncode == 1 and res.stderr.startswith(message) and res.stderr.count("\n") == 1, res.stderr


@pytest.mark.parametrize("ci, outcome", [("1", pytest.fail.Exception), ("", pytest.skip.Exception)])
def test_a_missing_browser_fails_in_ci_and_skips_elsewhere(monkeypatch, ci, outcome):
    from conftest import skip_or_fail

    monkeypatch.setenv("CI", ci)
    with pytest.raises(outcome, match="no chromium"):
        skip_or_fail("no chromium on PATH")
