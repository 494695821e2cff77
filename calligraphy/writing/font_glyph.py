"""A character of a user's font, drawn as an image: what ``text=... font=...`` writes from.

The font file is read by Pillow (FreeType); a TrueType/OpenType collection (``.ttc``/``.otc``) gives
its faces by ``index``.  Whether the font has the character is read from its character map (fontTools,
which matplotlib brings), since FreeType draws a missing character as the font's box-shaped
``.notdef`` glyph without a word.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np
from fontTools.ttLib import TTCollection, TTFont, TTLibError
from PIL import Image, ImageDraw, ImageFont

FONT_SUFFIXES = (".ttf", ".otf", ".ttc", ".otc")
GLYPH_SIZE = 128  # px: the character box's side in a rendered glyph, as the test sets are made
GLYPH_MARGIN = 0.08  # of the side on each edge: the em box's ink rarely reaches it


class FontError(ValueError):
    """A font file that cannot be read, or that lacks a character asked for."""


@lru_cache(maxsize=8)
def font_characters(path: str, index: int = 0) -> frozenset[int]:
    """The code points the font's face ``index`` maps to a glyph."""
    p = Path(path)
    if not p.is_file():
        raise FontError(f"font: {p} " + ("is not a file" if p.exists() else "does not exist"))
    if p.suffix.lower() not in FONT_SUFFIXES:
        raise FontError(f"font: {p} is not a font file (expected one of {', '.join(FONT_SUFFIXES)})")
    try:
        if p.suffix.lower() in (".ttc", ".otc"):
            fonts = TTCollection(str(p)).fonts
            if not 0 <= index < len(fonts):
                raise FontError(f"font: {p} holds {len(fonts)} faces, so font_index={index} is none of them")
            face = fonts[index]
        else:
            face = TTFont(str(p), lazy=True)
        cmap = face.getBestCmap() or {}
    except (TTLibError, OSError, AssertionError, KeyError) as e:
        raise FontError(f"font: {p} is not a readable font ({type(e).__name__}: {e})") from None
    return frozenset(cmap)


def missing_characters(text: str, path: str | Path, index: int = 0) -> list[str]:
    """The characters of ``text`` (spaces aside) that the font has no glyph for."""
    have = font_characters(str(path), index)
    return [c for c in text if not c.isspace() and ord(c) not in have]


def render_glyph(char: str, path: str | Path, index: int = 0, size: int = GLYPH_SIZE) -> np.ndarray:
    """(size, size) uint8: ``char`` in the font, dark ink on white, its em box filling the square
    less ``GLYPH_MARGIN`` on each side (the character box, as a calligrapher's grid square)."""
    missing = missing_characters(char, path, index)
    if missing:
        raise FontError(f"font: {Path(path).name} has no glyph for {missing[0]} (U+{ord(missing[0]):04X})")
    em = int(round(size * (1 - 2 * GLYPH_MARGIN)))
    font = ImageFont.truetype(str(path), em, index=index)
    canvas = Image.new("L", (size, size), 255)
    draw = ImageDraw.Draw(canvas)
    # the em box centred: FreeType's ascender/descender put the baseline; "mm" anchors the middle
    draw.text((size / 2, size / 2), char, font=font, fill=0, anchor="mm")
    return np.asarray(canvas, np.uint8).copy()
