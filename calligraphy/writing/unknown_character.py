"""A character image the user does not name: read among the data's characters, or split by its skeleton.

``unknown_strokes(gray, dark)`` returns the image cut into strokes (an ``ImageStrokes``, so every stroke
method writes it) and how it was found:

* **recognised**: ``calligraphy.writing.recognise`` reads the character with a confidence of at least
  ``RecognitionConfig.min_confidence``; the data's decomposition of it is registered to the image (the
  known-character path, ``character_image.image_strokes``);
* **skeleton**: otherwise the strokes are the image's skeleton (``skeleton_graph``), ordered and typed
  (``stroke_typing``); each stroke's ink is cut along its centre line as the known path cuts it.

Refused, one line each: no ink; several characters (``several_characters``); neither read nor readable
(a skeleton of no stroke or of more than the data's most strokes, or ink too thick for strokes).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import lru_cache

import cv2
import numpy as np

from calligraphy.data import load_records
from calligraphy.writing.character import CharacterError
from calligraphy.writing.character_image import (
    WORK,
    ImageStrokes,
    Registration,
    bbox,
    character_ink,
    iou,
    resample_box,
    segment,
)
from calligraphy.writing.recognise import Reading, RecognitionConfig, recognise
from calligraphy.writing.skeleton_graph import skeleton_strokes
from calligraphy.writing.stroke_typing import stroke_types, writing_order

SKELETON_PX = 128  # the skeleton is read in a box of this size: a stroke 4-10 px wide
BOX_FILL = 0.84  # the ink's longer side as a share of the skeleton's box (the data's glyphs fill about this)
MAX_HALF_WIDTH = 0.12  # ink thicker than this share of the box (half-width) is a blot, not strokes
# several characters: ink in groups along a line, separated by paper, each group as wide as the ink is tall
GROUP_SHARE = 0.6
UNREAD = "?"  # the name of a character found by its skeleton (not read): write.py's character=? asks for this path


@dataclass
class Found:
    path: str  # "recognised" or "skeleton"
    reading: Reading
    strokes: ImageStrokes

    def record(self) -> dict:
        return {"path": self.path, "read": self.reading.record(), "strokes_found": len(self.strokes.types)}


@lru_cache(maxsize=1)
def most_strokes() -> int:
    recs = load_records()
    return int(np.bincount(recs.char_codes - recs.char_codes.min()).max())


def groups(profile: np.ndarray) -> list[int]:
    """Lengths of the runs of ink along a projection profile."""
    runs, n = [], 0
    for inked in profile > 0:
        if inked:
            n += 1
        elif n:
            runs.append(n)
            n = 0
    return runs + ([n] if n else [])


def several_characters(ink: np.ndarray) -> int:
    """How many characters the ink shows side by side or one above another (1 for one character): runs of
    ink along the longer axis, split by paper, each at least ``GROUP_SHARE`` of the ink's other side."""
    x0, y0, x1, y1 = (int(v) for v in bbox(ink))
    crop = ink[y0:y1, x0:x1]
    wide = crop.shape[1] >= crop.shape[0]
    runs = groups(crop.sum(axis=0 if wide else 1))
    other = crop.shape[0] if wide else crop.shape[1]
    big = [r for r in runs if r >= GROUP_SHARE * other]
    return max(1, len(big)) if len(runs) > 1 else 1


def check_ink(ink: np.ndarray, source) -> None:
    where = source or "the image"
    if not ink.any():
        raise CharacterError(f"no ink in {where} after binarisation (empty image; wrong invert?)")
    half = half_width(ink)
    if half > MAX_HALF_WIDTH:
        raise CharacterError(
            f"{where} is neither a character of the data nor readable as strokes: its ink is {2 * half:.0%} of its "
            f"box thick (a blot; strokes are at most {2 * MAX_HALF_WIDTH:.0%})"
        )
    n = several_characters(ink)
    if n > 1:
        raise CharacterError(
            f"{where} shows {n} characters side by side; image= takes one (text=... font=... for several)"
        )


def skeleton_box(ink: np.ndarray) -> tuple[float, float, float]:
    x0, y0, x1, y1 = bbox(ink)
    side = max(x1 - x0, y1 - y0) / BOX_FILL
    return (x0 + x1) / 2 - side / 2, (y0 + y1) / 2 - side / 2, side


def half_width(ink: np.ndarray) -> float:
    """The ink's thickest half-width as a share of its skeleton box."""
    small = resample_box(ink, skeleton_box(ink), SKELETON_PX) >= 0.5
    return float(cv2.distanceTransform(small.astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE).max()) / SKELETON_PX


def skeleton_cut(ink: np.ndarray, reading: Reading, source) -> ImageStrokes:
    """The image's ink split into its skeleton's strokes, ordered, typed and cut."""
    box = skeleton_box(ink)
    small = resample_box(ink, box, SKELETON_PX) >= 0.5
    half = half_width(ink)
    lines = skeleton_strokes(small)
    if not 1 <= len(lines) <= most_strokes():
        raise CharacterError(
            f"{source or 'the image'} is neither a character of the data (read {reading.character} at confidence "
            f"{reading.confidence:.2f}) nor readable as strokes (its skeleton gives {len(lines)} strokes; a "
            f"character has 1 to {most_strokes()})"
        )
    uv = [(p + 0.5) / SKELETON_PX for p in lines]
    order = writing_order(uv)
    uv = [uv[k].astype(np.float32) for k in order]
    fixed = (resample_box(ink, box) >= 0.5).astype(np.uint8)
    width = max(2, int(round(2 * half * WORK)))
    placed = []
    for p in uv:
        canvas = np.zeros((WORK, WORK), np.uint8)
        cv2.polylines(canvas, [np.round(p * WORK - 0.5).astype(np.int32)], False, 1, width)
        placed.append(canvas.astype(np.float32))
    cut = segment(fixed, placed)
    inked = [k for k in range(len(uv)) if cut[k].any()]  # a centre line whose ink all went to others is no stroke
    uv, placed, cut = [uv[k] for k in inked], [placed[k] for k in inked], cut[inked]
    reg = Registration(box, np.eye(2, 3), [np.eye(2, 3)] * len(uv), iou(np.maximum.reduce(placed), fixed))
    return ImageStrokes(
        folder=source,
        files=[source] * len(uv),
        types=stroke_types(uv),
        ink=cut,
        medians=uv,
        registration=reg,
        char=UNREAD,
        image_shape=tuple(ink.shape[:2]),
    )


def unknown_strokes(gray: np.ndarray, ink_is_dark: bool, source=None, config: RecognitionConfig | None = None) -> Found:
    """A character image (uint8 gray) the user does not name, cut into strokes: recognised, else by its skeleton."""
    config = config or RecognitionConfig()
    ink = character_ink(gray, ink_is_dark)
    check_ink(ink, source)
    reading = recognise(gray, ink_is_dark, config)
    if reading.sure(config):
        return Found(
            "recognised", reading, replace(reading.strokes, folder=source, files=[source] * len(reading.strokes.types))
        )
    return Found("skeleton", reading, skeleton_cut(ink, reading, source))
