"""The page (python -m calligraphy.app) in a real browser: Debian's Chromium driven by Playwright
(``executable_path``: no browser download).  The page is started on a free localhost port as a user
starts it; a stroke drawn on its canvas with the mouse, a character image uploaded, a bad image
refused.  ``CALLIGRAPHY_PAGE_SCREENSHOT=docs/page.png`` makes the drawing test save the README's
screenshot there."""

import csv
import io
import json
import math
import os
import re
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from calligraphy.app.settings import BUILT_IN
from calligraphy.writing.outputs import CSV_HEADER

ROOT = Path(__file__).resolve().parents[1]
GLYPH = ROOT / "tests/data/font_characters/noto_sans_sc/丁.png"  # 丁: two strokes, both in the data
START_S = 180  # the page's start (torch, Warp, gradio) on a loaded 2-core CPU
WRITE_MS = 120_000  # one write, on the same
pytestmark = pytest.mark.xdist_group("page")  # one worker starts the page and the browser once for all three


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.terminate()
        proc.wait(timeout=30)


@pytest.fixture(scope="session", autouse=True)
def server_process():
    """The page as a user starts it, on a free port, started first: it loads while the tiny run trains.
    Session-scoped for that order alone (pytest sets up a test's session fixtures, tiny_run among them,
    before its module ones, and an autouse one first): the page stops with this module (below)."""
    port = free_port()
    cmd = [sys.executable, "-m", "calligraphy.app", "--port", str(port), "device=cpu"]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    yield proc, f"http://127.0.0.1:{port}/"
    stop(proc)


@pytest.fixture(scope="module", autouse=True)
def page_stops_with_the_module(server_process):
    """The page's server stopped once this module's tests are done: idle, gradio's event loop still polls
    every millisecond (7% of a core), which the rest of the worker's session would pay."""
    yield
    stop(server_process[0])


@pytest.fixture(scope="module")
def server(server_process):
    """The page's URL, once it answers."""
    proc, url = server_process
    deadline = time.monotonic() + START_S
    while True:
        try:
            urllib.request.urlopen(url, timeout=2)
            return url
        except OSError:
            if proc.poll() is not None or time.monotonic() > deadline:
                proc.kill()
                pytest.fail(f"the page did not start: {proc.communicate()[0][-3000:]}")
            time.sleep(0.3)


@pytest.fixture(scope="module")
def browser(chromium):
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        # --no-sandbox: containers run as root, where Chromium's sandbox refuses to start
        b = p.chromium.launch(executable_path=chromium, args=["--no-sandbox"])
        yield b
        b.close()


@pytest.fixture(scope="module")
def context(browser):
    """One browser profile for the module's pages: the page's scripts load from its cache after the first."""
    c = browser.new_context(viewport={"width": 1400, "height": 1000}, accept_downloads=True)
    yield c
    c.close()


@pytest.fixture
def page(context, server):
    p = context.new_page()
    p.set_default_timeout(WRITE_MS)
    p.goto(server)
    p.wait_for_selector("#canvas canvas")
    yield p
    p.close()


def choose(page, dropdown: str, option: str):
    """Pick ``option`` of a gradio dropdown by its label's text."""
    page.click(f"{dropdown} input")
    page.get_by_role("option", name=option).click()


def written(page) -> float:
    """Wait for the write; the IoU the page shows."""
    page.wait_for_selector("#summary .iou, #error .error")
    assert page.inner_text("#error") == "", page.inner_text("#error")
    return float(page.inner_text("#summary .iou"))


def download(page, name: str, into: Path) -> Path:
    """Download the file ``name`` from the page's list of the files the write wrote."""
    with page.expect_download() as d:
        page.click(f'#files a[download="{name}"]')
    path = into / name
    d.value.save_as(path)
    return path


def test_a_stroke_drawn_on_the_canvas_is_written_and_its_files_download(tiny_run, page, tmp_path):
    page.click('#canvas button[aria-label="Brush"]')
    box = page.locator("#canvas canvas").first.bounding_box()
    cx, cy = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2  # the paper is centred in the canvas
    page.mouse.move(cx - 100, cy + 15)
    page.mouse.down()
    # a slightly rising 横, left to right, in four moves of the held mouse: the brush joins the points in
    # straight lines, so twenty points on the same line drew the same stroke but for its round joins (49 of
    # its 5,800 ink pixels); each move redraws the canvas, 0.4 s of CPU in Chromium's software WebGL
    for i in range(1, 5):
        page.mouse.move(cx - 100 + 50 * i, cy + 15 - 7.5 * i)
    page.mouse.up()
    page.get_by_label("policy").check()
    page.fill("#writer input", str(tiny_run))  # a run folder typed in, as a user names one of theirs
    page.press("#writer input", "Enter")
    choose(page, "#draw-stroke", "j  横  horizontal")
    page.click("#write-draw")
    iou = written(page)

    joints = download(page, "joints.csv", tmp_path)
    with open(joints) as f:
        rows = list(csv.DictReader(f))
    assert tuple(rows[0]) == CSV_HEADER and len(rows) > 10
    assert all(math.isfinite(float(v)) for r in rows for v in r.values())
    assert {r["pen"] for r in rows} == {"1"}  # one stroke: on the paper throughout
    record = json.loads(download(page, "waypoints.json", tmp_path).read_text())
    assert record["written"]["iou"] == iou and record["method"] == "policy"  # the IoU shown is the write's
    assert record["class"]["letter"] == "j" and record["run"]["run_dir"] == str(tiny_run.resolve())
    assert Image.open(record["image"]["path"]).size == (320, 320)  # what was drawn: the canvas, as the writer read it
    gif = Image.open(download(page, "writing.gif", tmp_path))
    assert gif.n_frames > 1
    for gallery in ("#previews", "#animations"):  # target | written, and the arm writing it, shown and loaded
        widths = page.eval_on_selector_all(f"{gallery} img", "imgs => imgs.map(i => i.naturalWidth)")
        assert widths and all(w > 0 for w in widths), (gallery, widths)
    shot = os.environ.get("CALLIGRAPHY_PAGE_SCREENSHOT")
    if shot:  # the README's: the same stroke fitted (the tiny run's actor has learnt nothing to show)
        page.get_by_label("fit").check()
        choose(page, "#writer", BUILT_IN)  # fit takes no run
        page.click("#write-draw")
        page.wait_for_selector("#summary:has-text('by fit'), #error .error")
        assert page.inner_text("#error") == ""
        at_the_end_of_the_stroke(page)
        page.screenshot(path=shot, full_page=True)


def at_the_end_of_the_stroke(page, cycle_s: float = 2.5):
    """Wait until the arm's animation shows the whole stroke (its held last frame): the most ink seen over
    one loop of the GIF, seen again."""

    def ink() -> int:
        shot = np.asarray(Image.open(io.BytesIO(page.locator("#animations").screenshot())).convert("L"))
        return int((shot < 128).sum())

    seen = []
    deadline = time.monotonic() + cycle_s
    while time.monotonic() < deadline:
        seen.append(ink())
    while ink() < 0.95 * max(seen):
        pass


def test_a_character_image_is_written_as_it_shows_the_character(page, tmp_path):
    page.get_by_role("tab", name="Character image").click()
    page.set_input_files("#character-file input[type=file]", str(GLYPH))
    page.fill("#character textarea, #character input", "丁")
    page.get_by_label("oracle").check()
    page.click("#write-character")
    iou = written(page)
    assert 0.5 < iou <= 1  # the data's strokes of 丁, registered to the glyph (RESULTS.md: 0.58 on average)
    assert "character 丁 (2 strokes) by oracle" in page.inner_text("#summary")
    names = {a.get_attribute("download") for a in page.locator("#files a[download]").all()}
    assert {"joints.csv", "waypoints.json", "preview.png", "writing.gif", "written.png"} <= names
    record = json.loads(download(page, "waypoints.json", tmp_path).read_text())
    assert record["character"] == "丁" and record["written"]["iou"] == iou


def test_a_bad_image_is_the_one_error_line_the_command_line_gives(page, tmp_path):
    bad = tmp_path / "not_an_image.png"
    bad.write_text("hello")
    cli = subprocess.Popen(  # write.py on the same file, side by side with the page
        [sys.executable, "write.py", "method=fit", f"image={bad}"], cwd=ROOT, stderr=subprocess.PIPE, text=True
    )
    page.get_by_role("tab", name="Stroke image").click()
    page.set_input_files("#stroke-file input[type=file]", str(bad))
    page.get_by_label("fit").check()
    page.click("#write-stroke")
    page.wait_for_selector("#error .error")
    line = page.inner_text("#error")
    assert re.fullmatch(r"error: image \S+/not_an_image\.png is not a readable image[^\n]*", line), line
    assert page.inner_text("#summary") == "" and page.locator("#files a[download]").count() == 0
    uploaded = line.split()[2]  # the page's copy of the file
    assert cli.wait(timeout=WRITE_MS / 1000) == 1 and cli.stderr.read().strip() == line.replace(uploaded, str(bad))
