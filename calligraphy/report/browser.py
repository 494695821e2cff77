"""Headless Chromium: a screenshot of the HTML report (for the docs) and its rendered DOM (for tests)."""

from __future__ import annotations

import shutil
import subprocess
import tempfile
from pathlib import Path

__all__ = ["find_chromium", "dump_dom", "screenshot"]

NAMES = ("chromium", "chromium-browser", "google-chrome")


def find_chromium() -> str | None:
    for name in NAMES:
        path = shutil.which(name)
        if path:
            return path
    return None


def _run(args: list[str], timeout: float) -> subprocess.CompletedProcess:
    exe = find_chromium()
    if exe is None:
        raise RuntimeError(
            f"no Chromium found (looked for {', '.join(NAMES)} on PATH); install one, e.g. `apt-get install chromium`"
        )
    # its own throw-away profile: a headless run must not touch (or lock) a user's profile;
    # --no-sandbox because containers usually run as root, where Chromium's sandbox refuses to start
    with tempfile.TemporaryDirectory(prefix="report-chromium-") as profile:
        cmd = [
            exe,
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--hide-scrollbars",
            f"--user-data-dir={profile}",
            *args,
        ]
        res = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    if res.returncode != 0:
        raise RuntimeError(f"{exe} failed ({res.returncode}): {res.stderr[-1500:]}")
    return res


def screenshot(
    html_path: str | Path, png_path: str | Path, window: tuple[int, int] = (1200, 2000), timeout: float = 120
) -> Path:
    html_path, png_path = Path(html_path).resolve(), Path(png_path).resolve()
    png_path.parent.mkdir(parents=True, exist_ok=True)
    _run([f"--screenshot={png_path}", f"--window-size={window[0]},{window[1]}", html_path.as_uri()], timeout)
    if not png_path.is_file():
        raise RuntimeError(f"Chromium exited without writing {png_path}")
    return png_path


def dump_dom(html_path: str | Path, timeout: float = 120) -> str:
    return _run(["--dump-dom", Path(html_path).resolve().as_uri()], timeout).stdout
