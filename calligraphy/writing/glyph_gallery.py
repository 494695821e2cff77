"""Every character of the built-in data as one cheap descriptor: the shortlist of ``recognise``.

Each of the data's characters is drawn once from its strokes' outlines (``GALLERY_PX`` px) and turned
into a descriptor that a character image of another hand or font shares with it:

* **moment normalisation** (the ink's centroid to the centre, its second moments to a fixed spread,
  x and y apart): a glyph's aspect and the place of its parts differ from font to font far more than
  its strokes' directions do (a bounding box kept 50% of the Noto glyphs' true character in the first
  50 candidates, moments 70%);
* **8-direction gradient features** on a 12 x 12 grid (the edges' directions, blurred, pooled per cell),
  square-rooted and unit-normalised, so a cosine compares two glyphs.

The descriptors (6,807 x 1,152 float32, 31 MB) are built in about 20 s and cached in the project's
cache folder (``calligraphy.core.cache``), keyed by the data's file and these settings, with a
checksum of the array: a cache file that cannot be read or whose checksum fails is said so in one
line on stderr and rebuilt.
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

GALLERY_PX = 64  # a data glyph drawn at this size: its thinnest strokes still 2 px wide
NORM_PX = 48  # the normalised square the descriptor is read in
GRID = 12  # cells a side: finer grids split a stroke's edges over cells (8: 41% first, 12: 45%, 16: 44%)
DIRECTIONS = 8
MOMENT_SPREAD = 4.4  # the normalised square's side in standard deviations of the ink (moment normalisation)
QUERY_PX = 128  # a query's ink is cropped and resized to at most this before normalising (any input size)
VERSION = 1  # bump when the descriptor changes: the cache key changes with it


def normalise(mask: np.ndarray) -> np.ndarray:
    """(H, W) {0, 1} ink -> (NORM_PX, NORM_PX) float: centroid to the centre, x and y spread fixed."""
    ys, xs = np.nonzero(mask)
    crop = mask[ys.min() : ys.max() + 1, xs.min() : xs.max() + 1].astype(np.float32)
    f = min(1.0, QUERY_PX / max(crop.shape))
    if f < 1.0:
        crop = cv2.resize(crop, None, fx=f, fy=f, interpolation=cv2.INTER_AREA)
    m = cv2.moments(crop)
    cx, cy = m["m10"] / m["m00"], m["m01"] / m["m00"]
    # at least a pixel's spread: a single line has no second moment across it
    sx = NORM_PX / (MOMENT_SPREAD * max(np.sqrt(m["mu20"] / m["m00"]), 1.0))
    sy = NORM_PX / (MOMENT_SPREAD * max(np.sqrt(m["mu02"] / m["m00"]), 1.0))
    a = np.array([[sx, 0.0, NORM_PX / 2 - sx * cx], [0.0, sy, NORM_PX / 2 - sy * cy]])
    return cv2.warpAffine(crop, a, (NORM_PX, NORM_PX), flags=cv2.INTER_LINEAR)


def descriptor(mask: np.ndarray) -> np.ndarray:
    """(GRID * GRID * DIRECTIONS,) float32 unit vector of one glyph's ink."""
    m = cv2.GaussianBlur(normalise(mask), (0, 0), 1.0)
    gx, gy = cv2.Sobel(m, cv2.CV_32F, 1, 0), cv2.Sobel(m, cv2.CV_32F, 0, 1)
    magnitude, angle = np.hypot(gx, gy), np.arctan2(gy, gx)
    planes = []
    for k in range(DIRECTIONS):
        plane = np.maximum(np.cos(angle - 2 * np.pi * k / DIRECTIONS), 0.0) ** 2 * magnitude
        plane = cv2.GaussianBlur(plane, (0, 0), NORM_PX / GRID / 2)
        planes.append(cv2.resize(plane, (GRID, GRID), interpolation=cv2.INTER_AREA).ravel())
    f = np.sqrt(np.concatenate(planes))
    return (f / max(float(np.linalg.norm(f)), 1e-12)).astype(np.float32)


def data_glyphs(size: int = GALLERY_PX) -> tuple[np.ndarray, np.ndarray]:
    """((C,) code points, (C, size, size) uint8 glyphs): every character of the data, its strokes in union."""
    recs = load_records()
    order = np.argsort(recs.char_codes, kind="stable")
    codes, starts = np.unique(recs.char_codes[order], return_index=True)
    polys = flatten(recs, order)
    bounds = [*starts.tolist(), len(order)]
    glyphs = np.zeros((len(codes), size, size), np.uint8)
    for i in range(len(codes)):
        for s in range(bounds[i], bounds[i + 1]):
            glyphs[i] |= rasterise(polys[s], size, 4).astype(np.uint8)
    return codes, glyphs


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
    features: np.ndarray  # (C, D) float32 unit descriptors

    def nearest(self, mask: np.ndarray, k: int) -> list[tuple[str, float]]:
        """The ``k`` characters whose descriptor is nearest (cosine) to the ink's, best first."""
        sims = self.features @ descriptor(mask)
        top = np.argsort(-sims)[:k]
        return [(chr(int(self.codes[i])), float(sims[i])) for i in top]


def cache_key() -> str:
    settings = f"{VERSION}:{GALLERY_PX}:{NORM_PX}:{GRID}:{DIRECTIONS}:{MOMENT_SPREAD}:{QUERY_PX}"
    data = (DATA_DIR / "meta.json").read_bytes() + (DATA_DIR / "strokes.npy.gz").stat().st_size.to_bytes(8, "little")
    return hashlib.sha256(settings.encode() + data).hexdigest()[:16]


def checksum(codes: np.ndarray, features: np.ndarray) -> str:
    return hashlib.sha256(codes.tobytes() + features.tobytes()).hexdigest()


def read_cache(path: Path) -> Gallery:
    """The cached gallery; ValueError naming what is wrong with a file that is not one."""
    try:
        with np.load(path, allow_pickle=False) as z:
            codes, features, stored = z["codes"], z["features"], str(z["checksum"])
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as e:
        raise ValueError(f"unreadable ({type(e).__name__})") from None
    if features.ndim != 2 or len(codes) != len(features) or checksum(codes, features) != stored:
        raise ValueError("its checksum does not match its arrays")
    return Gallery(codes, features)


def build_gallery(path: Path) -> Gallery:
    codes, glyphs = data_glyphs()
    features = np.stack([descriptor(g) for g in glyphs])
    buf = io.BytesIO()
    np.savez(buf, codes=codes, features=features, checksum=np.array(checksum(codes, features)))
    write_atomic(path, lambda f: f.write(buf.getvalue()))
    return Gallery(codes, features)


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
