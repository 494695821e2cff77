"""The bounds of one write (``WriteLimits``, calligraphy/config/limits.py), checked where the write
first knows each number, before it allocates in proportion to it: a number over its bound is a
``WriteError`` naming the bound (``limits.max_strokes=64``) and the number asked for.

For a page: build one ``WriteLimits`` (lower than the defaults where the machine is small) and pass it
as ``limits=`` to every ``write_stroke`` / ``write_text`` / ``write_character`` call, check an upload's
size against ``max_image_bytes`` before saving it, and bound each request's wall time itself (a write
runs in the calling thread: run it in a worker and give up on it after the page's own time limit).
"""

from __future__ import annotations

import re
from itertools import islice
from pathlib import Path

from calligraphy.config.limits import WriteLimits
from calligraphy.writing.errors import WriteError

__all__ = ["DEFAULT_LIMITS", "WriteLimits", "check_count", "check_strokes_input", "check_writer"]

DEFAULT_LIMITS = WriteLimits()
SVG_PATH_TAG = re.compile(rb"<(?:[\w.-]+:)?path\b")  # <path, or a namespaced <svg:path


def check_count(what: str, n: int, bound: str, limits: WriteLimits) -> None:
    """A WriteError unless ``n`` (of ``what``) is at most ``limits.<bound>``."""
    most = getattr(limits, bound)
    if n > most:
        raise WriteError(f"{what}: {n:,}, over the limit limits.{bound}={most:,}")


def check_writer(writer_cfg, limits: WriteLimits, where: str) -> None:
    """The robot a run writes with (its config.yaml, which anyone may have edited): its waypoints a
    stroke and its image side within the limits."""
    check_count(f"{where}: robot.n_waypoints", int(writer_cfg.n_waypoints), "max_waypoints", limits)
    check_count(f"{where}: robot.resolution", int(writer_cfg.resolution), "max_resolution", limits)


def check_strokes_input(path, limits: WriteLimits) -> None:
    """strokes=, before any of it is read: an SVG file's bytes, a folder's files (one a stroke)."""
    path = Path(path)
    if path.suffix.lower() == ".svg" and path.is_file():
        check_count(f"strokes: the bytes of {path}", path.stat().st_size, "max_svg_bytes", limits)
        # each path is rasterised before the strokes are counted: count the tags first (an upper bound)
        tags = len(SVG_PATH_TAG.findall(path.read_bytes()))
        check_count(f"strokes: the <path> elements of {path}", tags, "max_strokes", limits)
    elif path.is_dir():
        visible = (p for p in path.iterdir() if p.is_file() and not p.name.startswith("."))
        if sum(1 for _ in islice(visible, limits.max_strokes + 1)) > limits.max_strokes:  # millions: not listed whole
            raise WriteError(
                f"strokes: {path} holds more than limits.max_strokes={limits.max_strokes:,} files (one a stroke)"
            )
