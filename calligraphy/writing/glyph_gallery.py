"""Every character of the built-in data as one cheap descriptor: the shortlist of ``recognise``.

Each of the data's characters is drawn from its strokes (``GALLERY_PX`` px) and each drawing turned into
a descriptor that a character image of another hand or font shares with it
(``calligraphy.writing.glyph_descriptor``: moment and pseudo-2D line-density normalisations, 8-direction
gradient features).  A character is drawn twice, by its outlines and by its medians at an even width
(``MEDIAN_PX``, as a Hei or Song font draws a stroke), and where its leading strokes make a short left
radical (a 口 of 吓) twice more with that radical stretched tall (``stretched_radical``), as other fonts
draw it; a character's similarity is the best of its drawings'.

The descriptors (14,658 drawings of 6,807 characters x 2,304, float16 on disk, 68 MB) are built in about
a minute and cached in the project's cache folder (``calligraphy.core.cache``), keyed by the data's file and
these settings, with a checksum of the arrays: a cache file that cannot be read or whose checksum fails
is said so in one line on stderr and rebuilt.
"""

from __future__ import annotations

import hashlib
import io
import sys
import zipfile
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import cv2
import numpy as np

from calligraphy.core.cache import cache_dir
from calligraphy.core.checkpoint import write_atomic
from calligraphy.data import DATA_DIR, load_records
from calligraphy.data.raster import flatten, rasterise
from calligraphy.writing import glyph_descriptor as gd
from calligraphy.writing.glyph_descriptor import descriptor

GALLERY_PX = 64  # a data glyph drawn at this size: its thinnest strokes still 2 px wide
MEDIAN_PX = 3  # the medians' width at GALLERY_PX, about a Hei font's stroke (2 and 3 alike, 5 worse)
VERSION = 2  # bump when the descriptor or the gallery changes: the cache key changes with it
# a left radical (the leading strokes, in writing order, within this share of the glyph's width, and the
# strokes after it starting right of its middle) shorter than RADICAL_SHORT of the glyph's height is drawn
# a second time stretched over RADICAL_SPAN of it, centred
RADICAL_WIDE = 0.45
RADICAL_SHORT = 0.7
RADICAL_SPAN = 0.8


@dataclass(frozen=True)
class Shape:
    """One data character's strokes in writing order, in its character box (u right, v down, [0, 1])."""

    outlines: list[list[np.ndarray]]  # per stroke its outline's polygons
    medians: list[np.ndarray]  # per stroke its centre line (M, 2)


def shapes_of(recs, idx: np.ndarray, starts: np.ndarray) -> list[Shape]:
    """The shapes of the strokes ``idx`` (records, grouped by character, each group from ``starts``)."""
    polys = flatten(recs, idx)
    medians = [recs.median(int(i)).astype(np.float64) / 1024.0 for i in idx]  # font units, y up from 900
    medians = [np.stack([m[:, 0], 900.0 / 1024.0 - m[:, 1]], axis=1) for m in medians]
    bounds = [*np.asarray(starts).tolist(), len(idx)]
    return [Shape(polys[a:b], medians[a:b]) for a, b in zip(bounds[:-1], bounds[1:])]


def data_shapes() -> tuple[np.ndarray, list[Shape]]:
    """((C,) code points, each character's ``Shape``), in code-point order."""
    recs = load_records()
    order = np.argsort(recs.char_codes, kind="stable")
    codes, starts = np.unique(recs.char_codes[order], return_index=True)
    return codes, shapes_of(recs, order, starts)


def shape(char: str) -> Shape:
    """One data character's ``Shape``."""
    recs = load_records()
    return shapes_of(recs, np.nonzero(recs.char_codes == ord(char))[0], np.array([0]))[0]


def extent(outlines: list[list[np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
    """((u, v) lowest, (u, v) highest) of the strokes' outlines."""
    points = np.concatenate([p for s in outlines for p in s])
    return points.min(axis=0), points.max(axis=0)


def left_radical(outlines: list[list[np.ndarray]]) -> int:
    """How many leading strokes make a short left radical (a 口 of 吓, a 日 of 旰), 0 for none."""
    (gx0, gy0), (gx1, gy1) = extent(outlines)
    n = 0
    while n + 1 < len(outlines) and extent(outlines[: n + 1])[1][0] - gx0 <= RADICAL_WIDE * (gx1 - gx0):
        n += 1
    if n < 2:  # one stroke (a 亻's 丿) is no radical to stretch
        return 0
    (x0, y0), (x1, y1) = extent(outlines[:n])
    rest_x0 = extent(outlines[n:])[0][0]
    return n if rest_x0 >= (x0 + x1) / 2 and y1 - y0 < RADICAL_SHORT * (gy1 - gy0) else 0


def stretched_radical(shape: Shape) -> Shape | None:
    """The shape with its short left radical stretched tall, or None where there is none.  A Kai hand
    writes a 口 of 吓 small and high, the Song and Hei fonts (and many hands) tall and narrow, which the
    descriptor takes for a 日 of 旰 (on a third font, WenQuanYi Zen Hei, 34 of 303 characters' shortlists
    of 10 missed the true character, 21 with the stretched radicals)."""
    n = left_radical(shape.outlines)
    if not n:
        return None
    (_, gy0), (_, gy1) = extent(shape.outlines)
    (_, y0), (_, y1) = extent(shape.outlines[:n])
    k, centre, middle = RADICAL_SPAN * (gy1 - gy0) / (y1 - y0), (y0 + y1) / 2, (gy0 + gy1) / 2
    tall = lambda p: np.stack([p[:, 0], middle + (p[:, 1] - centre) * k], axis=1)  # noqa: E731
    outlines = [[tall(p) for p in s] for s in shape.outlines[:n]] + shape.outlines[n:]
    return Shape(outlines, [tall(m) for m in shape.medians[:n]] + shape.medians[n:])


def drawings(shape: Shape, size: int = GALLERY_PX) -> list[np.ndarray]:
    """(size, size) uint8 {0, 1} drawings of a shape: its outlines, and its medians at ``MEDIAN_PX``
    (a font of even strokes matches the data's centre lines better than the Kai hand's swelling ones)."""
    outline = np.zeros((size, size), np.uint8)
    for s in shape.outlines:
        outline |= rasterise(s, size, 4).astype(np.uint8)
    big, fraction = 4 * size, 16  # drawn at 4 times the size, at 1/16 px, then area-averaged down
    lines = np.zeros((big, big), np.uint8)
    for m in shape.medians:
        cv2.polylines(lines, [np.round((m * big - 0.5) * fraction).astype(np.int32)], False, 1, 4 * MEDIAN_PX, 8, 4)
    median = cv2.resize(lines.astype(np.float32), (size, size), interpolation=cv2.INTER_AREA) >= 0.5
    return [outline, median.astype(np.uint8)]


def character_drawings(shape: Shape) -> list[np.ndarray]:
    """Every drawing of one character the gallery holds: as the data draw it and with a stretched radical."""
    tall = stretched_radical(shape)
    return drawings(shape) + (drawings(tall) if tall is not None else [])


def glyph(char: str, size: int) -> np.ndarray:
    """(size, size) float32 {0, 1}: one data character's strokes in union, in its character box."""
    recs = load_records()
    idx = np.nonzero(recs.char_codes == ord(char))[0]
    out = np.zeros((size, size), np.float32)
    for polys in flatten(recs, idx):
        out = np.maximum(out, rasterise(polys, size, 2))
    return out


@dataclass(frozen=True)
class Gallery:
    codes: np.ndarray  # (C,) uint32 code points
    features: np.ndarray  # (R, D) float32 unit descriptors, one a drawing
    owner: np.ndarray  # (R,) int32: the character (index into codes) each drawing is of

    def nearest(self, mask: np.ndarray, k: int) -> list[tuple[str, float]]:
        """The ``k`` characters whose descriptor is nearest (cosine, the best of a character's drawings)
        to the ink's, best first."""
        sims = np.full(len(self.codes), -np.inf, np.float32)
        np.maximum.at(sims, self.owner, self.features @ descriptor(mask))
        top = np.argsort(-sims)[:k]
        return [(chr(int(self.codes[i])), float(sims[i])) for i in top]


def cache_key() -> str:
    settings = (
        f"{VERSION}:{GALLERY_PX}:{gd.NORM_PX}:{gd.GRID}:{gd.DIRECTIONS}:{gd.MOMENT_SPREAD}:{gd.QUERY_PX}:"
        f"{gd.STRIPS}:{gd.DENSITY_FLOOR}:{gd.DENSITY_MARGIN}:{MEDIAN_PX}:{RADICAL_WIDE}:{RADICAL_SHORT}:{RADICAL_SPAN}"
    )
    data = (DATA_DIR / "meta.json").read_bytes() + (DATA_DIR / "strokes.npy.gz").stat().st_size.to_bytes(8, "little")
    return hashlib.sha256(settings.encode() + data).hexdigest()[:16]


def checksum(codes: np.ndarray, features: np.ndarray, owner: np.ndarray) -> str:
    return hashlib.sha256(codes.tobytes() + features.tobytes() + owner.tobytes()).hexdigest()


def read_cache(path: Path) -> Gallery:
    """The cached gallery; ValueError naming what is wrong with a file that is not one."""
    try:
        with np.load(path, allow_pickle=False) as z:
            codes, features, owner, stored = z["codes"], z["features"], z["owner"], str(z["checksum"])
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as e:
        raise ValueError(f"unreadable ({type(e).__name__})") from None
    if features.ndim != 2 or len(owner) != len(features) or checksum(codes, features, owner) != stored:
        raise ValueError("its checksum does not match its arrays")
    if owner.min() < 0 or owner.max() >= len(codes):
        raise ValueError("its drawings name characters it does not hold")
    return Gallery(codes, features.astype(np.float32), owner)


def build_gallery(path: Path, shapes: tuple[np.ndarray, list[Shape]] | None = None) -> Gallery:
    """Every data character's drawings' descriptors (``shapes``: the data's, or a few for a test), cached."""
    codes, characters = shapes if shapes is not None else data_shapes()
    features, owner = [], []
    for i, shape in enumerate(characters):
        for drawing in character_drawings(shape):
            features.append(descriptor(drawing))
            owner.append(i)
    # float16 halves the file; a cosine moves by about 1e-4, a tenth of the margins the reading weighs
    features, owner = np.stack(features).astype(np.float16), np.array(owner, np.int32)
    buf = io.BytesIO()
    np.savez(buf, codes=codes, features=features, owner=owner, checksum=np.array(checksum(codes, features, owner)))
    write_atomic(path, lambda f: f.write(buf.getvalue()))
    return Gallery(codes, features.astype(np.float32), owner)


@lru_cache(maxsize=1)
def gallery(folder: str | None = None) -> Gallery:
    """Every data character's descriptor, from the cache (built there the first time, rebuilt when corrupt)."""
    path = Path(folder if folder is not None else cache_dir()) / f"glyph_descriptors_{cache_key()}.npz"
    if path.is_file():
        try:
            return read_cache(path)
        except ValueError as e:
            print(f"warning: the glyph descriptor cache {path} is {e}: rebuilding it", file=sys.stderr)
    return build_gallery(path)
