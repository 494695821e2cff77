"""One glyph's ink as a descriptor that another font or hand of the same character shares: the shortlist's.

The ink is cropped to its bounding box and normalised twice, each time into a ``NORM_PX`` square, and each
normalised image gives **8-direction gradient features** on a ``GRID`` x ``GRID`` grid (the edges'
directions, blurred, pooled per cell, square-rooted, unit-normalised); the descriptor is the two side by
side, so a dot product of two descriptors is the mean of their two cosines:

* **moment normalisation** (the ink's centroid to the centre, its second moments to a fixed spread, x and
  y apart): a glyph's aspect and the place of its parts differ from font to font far more than its
  strokes' directions do (a bounding box kept 50% of the Noto glyphs' true character in the first 50
  candidates, moments 70%);
* **pseudo-2D line-density normalisation** (Liu & Marukawa, Pattern Recognition 38, 2005, after Tsukumo &
  Tanaka's line density): the space between strokes is evened out, x within each of ``STRIPS``
  overlapping horizontal bands and y within each of as many vertical bands, so that a part drawn
  narrow or short in one font and wide or tall in another fills the same share of the square.  One font
  packs a character's strokes where another spreads them; measured on a third font (WenQuanYi Zen Hei,
  303 characters of the data's training split, the tuning set), the true character was first for 63%
  with moments alone, 70% with line density along whole rows and columns, 73% in three bands, 76% with
  both descriptors side by side, and 82% with the gallery's further drawings of each character
  (``calligraphy.writing.glyph_gallery``: its medians at an even width, a short left radical stretched).
"""

from __future__ import annotations

import cv2
import numpy as np

NORM_PX = 48  # the normalised square the descriptor is read in
GRID = 12  # cells a side: finer grids split a stroke's edges over cells (8: 41% first, 12: 45%, 16: 44%)
DIRECTIONS = 8
MOMENT_SPREAD = 4.4  # the normalised square's side in standard deviations of the ink (moment normalisation)
QUERY_PX = 128  # a query's ink is cropped and resized to at most this before normalising (any input size)
STRIPS = 3  # the pseudo-2D bands a side (1: line density over whole rows; 3 and 5 alike on the tuning font)
# the line density's floor, as a share of its mean, added everywhere: without it a character's blank
# margins (no run of paper between two strokes) would vanish and a lone stroke fill the square
DENSITY_FLOOR = 1.0
DENSITY_MARGIN = 0.08  # paper around the line-density normalised ink, a share of the square on each side
FIXED_POINT_PASSES = 3  # x's maps depend on y and y's on x: a few passes settle each pixel's source


def crop(mask: np.ndarray) -> np.ndarray:
    """The ink's bounding box as float, resized down to at most ``QUERY_PX`` a side."""
    ys, xs = np.nonzero(mask)
    out = mask[ys.min() : ys.max() + 1, xs.min() : xs.max() + 1].astype(np.float32)
    f = min(1.0, QUERY_PX / max(out.shape))
    return cv2.resize(out, None, fx=f, fy=f, interpolation=cv2.INTER_AREA) if f < 1.0 else out


def moment_normalise(ink: np.ndarray) -> np.ndarray:
    """A cropped ink (``crop``) -> (NORM_PX, NORM_PX) float: centroid to the centre, x and y spread fixed."""
    m = cv2.moments(ink)
    cx, cy = m["m10"] / m["m00"], m["m01"] / m["m00"]
    # at least a pixel's spread: a single line has no second moment across it
    sx = NORM_PX / (MOMENT_SPREAD * max(np.sqrt(m["mu20"] / m["m00"]), 1.0))
    sy = NORM_PX / (MOMENT_SPREAD * max(np.sqrt(m["mu02"] / m["m00"]), 1.0))
    a = np.array([[sx, 0.0, NORM_PX / 2 - sx * cx], [0.0, sy, NORM_PX / 2 - sy * cy]])
    return cv2.warpAffine(ink, a, (NORM_PX, NORM_PX), flags=cv2.INTER_LINEAR)


def run_density(ink: np.ndarray) -> np.ndarray:
    """(H, W) bool -> float: each paper pixel between two ink pixels of its row gets 1 / the length of
    that run of paper (strokes close together are dense), paper open to the edge and ink 0."""
    h, w = ink.shape
    at = np.broadcast_to(np.arange(w), (h, w))
    last = np.maximum.accumulate(np.where(ink, at, -1), axis=1)
    after = np.minimum.accumulate(np.where(ink, at, w)[:, ::-1], axis=1)[:, ::-1]
    between = ~ink & (last >= 0) & (after < w)
    return np.where(between, 1.0 / np.maximum(after - last - 1, 1), 0.0)


def bands(t: np.ndarray) -> np.ndarray:
    """(STRIPS, *t.shape): hat weights of positions ``t`` in [0, 1] over the bands, summing to 1."""
    centres = np.linspace(0.0, 1.0, STRIPS).reshape((-1,) + (1,) * np.ndim(t))
    return np.maximum(0.0, 1.0 - np.abs(np.asarray(t)[None] - centres) * (STRIPS - 1))


def inverse_map(profile: np.ndarray, out: np.ndarray) -> np.ndarray:
    """Where in the input (pixel edges, 0..n) each output share ``out`` comes from, for the mapping that
    spreads a density ``profile`` (n,) evenly: its cumulative sum, floored; straight on past either end."""
    n = len(profile)
    h = profile + DENSITY_FLOOR * profile.mean() + 1e-6
    edges = np.concatenate([[0.0], np.cumsum(h)])
    x = np.interp(out, edges / edges[-1], np.arange(n + 1))
    return np.where(out < 0, out * n, np.where(out > 1, n + (out - 1) * n, x))


def pseudo_2d_normalise(ink: np.ndarray) -> np.ndarray:
    """A cropped ink (``crop``) -> (NORM_PX, NORM_PX) float, its line density evened out: x by the maps of
    ``STRIPS`` horizontal bands, y by those of as many vertical bands, each pixel's blended by its place."""
    h, w = ink.shape
    solid = ink >= 0.5
    rows, cols = run_density(solid), run_density(solid.T).T
    by_row, by_col = bands((np.arange(h) + 0.5) / h), bands((np.arange(w) + 0.5) / w)
    out = ((np.arange(NORM_PX) + 0.5) / NORM_PX - DENSITY_MARGIN) / (1 - 2 * DENSITY_MARGIN)
    xs = [inverse_map((b[:, None] * rows).sum(axis=0), out) for b in by_row]  # x's source, per horizontal band
    ys = [inverse_map((b[None, :] * cols).sum(axis=1), out) for b in by_col]
    u, v = np.meshgrid(np.arange(NORM_PX), np.arange(NORM_PX))
    x, y = np.mean([m[u] for m in xs], axis=0), np.mean([m[v] for m in ys], axis=0)
    for _ in range(FIXED_POINT_PASSES):
        wy, wx = bands(np.clip(y / h, 0, 1)), bands(np.clip(x / w, 0, 1))
        x, y = sum(wy[i] * xs[i][u] for i in range(STRIPS)), sum(wx[i] * ys[i][v] for i in range(STRIPS))
    return cv2.remap(ink, (x - 0.5).astype(np.float32), (y - 0.5).astype(np.float32), cv2.INTER_LINEAR)


def direction_features(m: np.ndarray) -> np.ndarray:
    """(GRID * GRID * DIRECTIONS,) float32 unit vector of a normalised image's edge directions."""
    m = cv2.GaussianBlur(m, (0, 0), 1.0)
    gx, gy = cv2.Sobel(m, cv2.CV_32F, 1, 0), cv2.Sobel(m, cv2.CV_32F, 0, 1)
    magnitude, angle = np.hypot(gx, gy), np.arctan2(gy, gx)
    planes = []
    for k in range(DIRECTIONS):
        plane = np.maximum(np.cos(angle - 2 * np.pi * k / DIRECTIONS), 0.0) ** 2 * magnitude
        plane = cv2.GaussianBlur(plane, (0, 0), NORM_PX / GRID / 2)
        planes.append(cv2.resize(plane, (GRID, GRID), interpolation=cv2.INTER_AREA).ravel())
    f = np.sqrt(np.concatenate(planes))
    return (f / max(float(np.linalg.norm(f)), 1e-12)).astype(np.float32)


def descriptor(mask: np.ndarray) -> np.ndarray:
    """(2 * GRID * GRID * DIRECTIONS,) float32 unit vector of one glyph's ink ({0, 1}, any size)."""
    ink = crop(mask)
    both = np.concatenate([direction_features(moment_normalise(ink)), direction_features(pseudo_2d_normalise(ink))])
    return both / np.float32(np.sqrt(2.0))
