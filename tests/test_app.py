"""The page's writes without a browser (calligraphy.app.request, .settings, .worker): write.py's config
and refusals, a folder per request, the time limit, the page's command line.  The page in Chromium:
tests/test_page.py."""

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from calligraphy.app import worker
from calligraphy.app.request import Requests
from calligraphy.app.settings import BUILT_IN, write_config
from calligraphy.config.compose import compose_config
from calligraphy.writing.errors import WriteError
from calligraphy.writing.refusal import refusal

ROOT = Path(__file__).resolve().parents[1]
GLYPH = ROOT / "tests/data/font_characters/noto_sans_sc/丁.png"
pytestmark = pytest.mark.xdist_group("app")  # one worker, one fork server of the writes (3 s of imports) for all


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


def test_a_write_past_the_time_limit_is_stopped_in_one_line_and_leaves_no_folder(requests, tmp_path):
    """method=fit on a character image takes seconds (15 s on the 2-core CPU): at 0.5 s it is stopped,
    its folder goes, and the next request, at the default limit, writes as ever."""
    hasty = Requests(requests.base, tmp_path, time_limit_s=0.5)
    start = time.monotonic()
    outcome = hasty.write(image=GLYPH, character="丁", method="fit")
    assert outcome.error == "error: the write took longer than the page's limit of 0.5 s (--time-limit)"
    assert time.monotonic() - start < 10  # the fork server's first imports (not counted) and the 0.5 s
    assert not outcome.files and not outcome.results and not any(tmp_path.iterdir())
    outcome = requests.write(character="丁", method="oracle")
    assert outcome.error is None and [r["character"] for r in outcome.results] == ["丁"]
    assert len(list(tmp_path.iterdir())) == 1 and outcome.previews


def sleeps_with_a_child(pid_file: str) -> None:
    """In the worker: start a process of its own (as writing.mp4 starts ffmpeg), say both pids, sleep."""
    child = subprocess.Popen(["sleep", "60"])
    Path(pid_file).write_text(f"{os.getpid()} {child.pid}")
    time.sleep(60)


def gone(pid: int) -> bool:
    """No such process, or only its exit status left (a zombie nobody has reaped yet)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] == "Z"
    except FileNotFoundError:
        return True


def test_a_call_past_its_deadline_is_killed_with_what_it_started(tmp_path):
    pid_file = tmp_path / "pids"
    with pytest.raises(worker.TimeLimitExceeded):
        worker.call(1.0, sleeps_with_a_child, str(pid_file))
    pids = [int(p) for p in pid_file.read_text().split()]
    deadline = time.monotonic() + 5
    while not all(map(gone, pids)) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert all(map(gone, pids)), pids


def refuses(message: str):
    raise WriteError(message)


def test_a_worker_s_exception_and_its_death_reach_the_caller():
    assert worker.call(30, len, "永字八法") == 4
    with pytest.raises(WriteError) as raised:
        worker.call(30, refuses, "no such stroke")
    assert str(raised.value) == "no such stroke"  # the page's line, as if raised here
    assert "in the worker process" in raised.value.__notes__[0]  # the worker's traceback, for a log
    with pytest.raises(worker.WorkerDied, match="exit code -9"):
        worker.call(30, os.kill, 0, signal.SIGKILL)  # pid 0: the worker's group, itself


@pytest.mark.parametrize(
    "args, message",
    [
        (["image=x.png"], "error: image= is given on the page for each write, not when it starts"),
        (["nosuch=1"], "error: Could not override 'nosuch'. (the keys and values are conf/write.yaml's)"),
        (["--run", "/nowhere"], "error: /nowhere does not exist (expected a run folder of train.py)"),
        (["--port", "0"], "error: --port must be 1..65535, got 0"),
        (["--time-limit", "inf"], "error: --time-limit must be a number of seconds > 0, got inf"),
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
