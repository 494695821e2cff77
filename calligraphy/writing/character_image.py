"""A whole character's image (a scan, a photo, a font glyph) split into the data's strokes of that character.

The data know each character's decomposition: its strokes in writing order, their types, medians and
outlines (``calligraphy.writing.character.DataStrokes``).  ``image_strokes(image, "永")`` registers that
decomposition to the image and cuts the image's ink into those strokes:

1. **The ink.** The paper's light is divided out (``envs.preprocess.flatten_paper``: a photo's uneven
   light, a shadow, a grey sheet), the image binarised (Otsu; dark ink on light paper or the reverse,
   the way that leaves the border paper), specks are dropped, and a square box around the ink becomes
   the character box (``Registration.box``): the glyph's bounding box sits in it where the data's
   glyph sits in its own.
2. **A global affine**, the data's glyph onto the image's ink: the two bounding boxes first, then
   OpenCV's ECC (``cv2.findTransformECC``) on blurred masks, coarse to fine; the estimate with the best
   overlap is kept (``global_affine``).
3. **Each stroke on its own**: an affine of its own from the global one, by ECC in a window around
   the stroke, kept where it explains more of the image's ink than the global one and stays close to it
   (a font's strokes differ in place and length from the data's, not in topology).
4. **Each pixel to the strokes that explain it**: an ink pixel inside a registered stroke's outline
   belongs to that stroke (at a crossing, to both, as the data's outlines overlap there), any other ink
   pixel to the nearest registered stroke; a stroke left without ink takes the ink nearest its outline.

The result is a ``FolderStrokes`` of the image's own ink per stroke, so every stroke method writes it
(``policy``, ``fit``), plus the registered medians: the ``oracle`` method writes the data's medians as
registered, with the press read off the image's stroke widths (the floor of what registration alone
gives).  All of it runs on the CPU in OpenCV; a 256 px character takes well under a second.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
import torch

from calligraphy.data.raster import half_widths_at, resample_polyline
from calligraphy.writing.character import CharacterError, DataStrokes, FolderStrokes, character_strokes
from calligraphy.writing.image_input import border
from envs.preprocess import flatten_paper

WORK = 256  # the registration's square, px: a stroke of the data is 8-40 px wide at this size
MIN_SPECK_FRACTION = 2e-4  # ink components smaller than this share of the image are dust, not ink
# ECC's coarse-to-fine schedule: Gaussian blur (px at WORK) of both masks at each pass
BLURS = (16.0, 8.0, 4.0, 2.0)
STROKE_BLURS = (6.0, 3.0)
STROKE_SCALE = 0.5  # a stroke's own affine is found at half the resolution: 4 times fewer pixels
# how far a stroke's own affine may move its points from the global one (share of the box) before it
# is taken for a jump onto a neighbour and the global affine kept
MAX_STROKE_SHIFT = 0.08
OWN_REACH = 4.0  # px at WORK: how far past the nearest ink a stroke that took none reaches for its own
ECC_CRITERIA = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 100, 1e-5)


@dataclass
class Registration:
    """How the data's glyph sits on the image: ``box`` (x0, y0, side) the character box in image
    pixels; ``glyph_to_box`` the global 2x3 affine from the data's character box (WORK px) to the
    image's (WORK px); ``strokes`` each stroke's own; ``iou`` the registered glyph against the ink."""

    box: tuple[float, float, float]
    glyph_to_box: np.ndarray
    strokes: list[np.ndarray]
    iou: float
    kept_own: list[bool] = field(default_factory=list)

    def to_image(self, uv: np.ndarray) -> np.ndarray:
        """(N, 2) points of the image's character box in [0, 1] -> image pixels (x, y)."""
        x0, y0, side = self.box
        return np.asarray(uv, np.float64) * side + (x0, y0)


@dataclass
class ImageStrokes(FolderStrokes):
    """A character image cut into the data's strokes of that character: ``ink`` (K, WORK, WORK) the
    image's ink of each stroke in the image's character box, ``medians`` (per stroke (M, 2) in [0, 1])
    the data's medians as registered, ``registration`` how."""

    medians: list[np.ndarray] = None
    registration: Registration = None
    char: str = ""
    image_shape: tuple[int, int] = (0, 0)  # the input image's (height, width), px
    found: dict | None = None  # a character the user did not name: how it was found (unknown_character.Found.record)
    has_oracle = True

    @property
    def name(self) -> str:
        return self.char

    def oracle(self, n: int, r_min: float, r_max: float) -> torch.Tensor:
        """(K, n, 3): the registered medians at n points, the press from the image's own stroke widths."""
        if not r_max > r_min:
            raise ValueError(f"need r_max > r_min, got r_min={r_min}, r_max={r_max}")
        rows = []
        for median, mask in zip(self.medians, self.ink):
            uv = np.clip(resample_polyline(median, n), 0.0, 1.0)
            r = half_widths_at(mask, uv, radius=0.03)
            z = np.clip((r - r_min) / (r_max - r_min), 0.0, 1.0)
            rows.append(np.concatenate([uv, z[:, None]], axis=1))
        return torch.from_numpy(np.stack(rows).astype(np.float32))


# ---- the ink -------------------------------------------------------------------------------------------
def character_ink(gray: np.ndarray, ink_is_dark: bool) -> np.ndarray:
    """(H, W) uint8 image -> {0, 1} ink: the paper's light divided out (``flatten_paper``: a photo's uneven
    light or shadow, a grey sheet), Otsu's binarisation, and the specks (dust, JPEG noise) dropped."""
    flat = flatten_paper(gray, ink_is_dark)
    blurred = cv2.GaussianBlur(flat, (3, 3), 0)  # JPEG blocks and sensor noise would speckle the threshold
    flag = cv2.THRESH_BINARY_INV if ink_is_dark else cv2.THRESH_BINARY
    _, ink = cv2.threshold(blurred, 0, 1, flag | cv2.THRESH_OTSU)
    count, labels, stats, _ = cv2.connectedComponentsWithStats(ink, connectivity=8)
    keep = stats[:, cv2.CC_STAT_AREA] >= max(4, MIN_SPECK_FRACTION * ink.size)
    keep[0] = False  # the background
    return keep[labels].astype(np.uint8)


def character_ink_is_dark(gray: np.ndarray) -> bool:
    """Dark ink on light paper, or the reverse, for a character's image: binarised both ways
    (``character_ink``), the right way leaves the border paper.  The border's level alone cannot tell
    under a photo's light (a vignette or a shadow makes the paper at the edges darker than the ink's
    threshold); a tie goes to the way with less ink, a character being mostly paper."""
    dark, light = character_ink(gray, True), character_ink(gray, False)
    return (border(dark).mean(), dark.mean()) <= (border(light).mean(), light.mean())


def bbox(mask: np.ndarray) -> tuple[float, float, float, float]:
    """(x0, y0, x1, y1) of a mask's nonzero pixels, edges of the pixels (x1, y1 exclusive)."""
    ys, xs = np.nonzero(mask)
    return float(xs.min()), float(ys.min()), float(xs.max() + 1), float(ys.max() + 1)


def character_box(ink: np.ndarray, glyph: np.ndarray) -> tuple[float, float, float]:
    """The square of the image (x0, y0, side) in which the ink's bounding box sits as the data glyph's
    bounding box sits in its character box (same centre, the longer side at the same share)."""
    gx0, gy0, gx1, gy1 = (v / glyph.shape[0] for v in bbox(glyph))
    ix0, iy0, ix1, iy1 = bbox(ink)
    glyph_long = max(gx1 - gx0, gy1 - gy0)
    side = max(ix1 - ix0, iy1 - iy0) / glyph_long
    cx, cy = (ix0 + ix1) / 2, (iy0 + iy1) / 2
    gcx, gcy = (gx0 + gx1) / 2, (gy0 + gy1) / 2
    return cx - gcx * side, cy - gcy * side, side


def resample_box(ink: np.ndarray, box: tuple[float, float, float], size: int = WORK) -> np.ndarray:
    """The image's ink inside ``box`` as a size x size float mask (area-averaged, paper outside)."""
    x0, y0, side = box
    scale = size / side
    # pixel centres: image pixel j (centre j + 0.5) is box coordinate (j + 0.5 - x0) * scale, box pixel index that - 0.5
    m = np.array([[scale, 0.0, (0.5 - x0) * scale - 0.5], [0.0, scale, (0.5 - y0) * scale - 0.5]])
    interpolation = cv2.INTER_AREA if scale < 1 else cv2.INTER_LINEAR
    return cv2.warpAffine(ink.astype(np.float32), m, (size, size), flags=interpolation, borderValue=0.0)


# ---- registration --------------------------------------------------------------------------------------
def bbox_affine(moving: np.ndarray, fixed: np.ndarray) -> np.ndarray:
    """The 2x3 affine taking ``moving``'s bounding box onto ``fixed``'s (x and y scaled apart)."""
    mx0, my0, mx1, my1 = bbox(moving)
    fx0, fy0, fx1, fy1 = bbox(fixed)
    sx, sy = (fx1 - fx0) / (mx1 - mx0), (fy1 - fy0) / (my1 - my0)
    return np.array([[sx, 0.0, fx0 - sx * mx0], [0.0, sy, fy0 - sy * my0]])


def invert(a: np.ndarray) -> np.ndarray:
    return cv2.invertAffineTransform(a.astype(np.float64))


def warp(mask: np.ndarray, a: np.ndarray, size: int = WORK) -> np.ndarray:
    """``mask`` (in the data's frame) drawn in the image's frame through ``a`` (data -> image)."""
    return cv2.warpAffine(mask.astype(np.float32), a.astype(np.float64), (size, size), flags=cv2.INTER_LINEAR)


def scaled(a: np.ndarray, f: float) -> np.ndarray:
    """The affine ``a`` between images resized by ``f`` (both of them)."""
    return np.concatenate([a[:, :2], a[:, 2:] * f], axis=1)


def ecc(
    fixed: np.ndarray,
    moving: np.ndarray,
    a: np.ndarray,
    blurs: tuple[float, ...],
    window: np.ndarray | None = None,
    f: float = 1.0,
) -> np.ndarray:
    """Refine ``a`` (moving -> fixed) by ECC on blurred masks, coarse to fine, on both images resized
    by ``f`` (ECC's cost is in pixels; a coarse pass needs few); ``window`` (fixed's frame) limits the
    pixels it compares.  A pass that does not converge keeps the last estimate."""
    if f != 1.0:
        size = (int(round(fixed.shape[1] * f)), int(round(fixed.shape[0] * f)))
        fixed, moving = (cv2.resize(m.astype(np.float32), size, interpolation=cv2.INTER_AREA) for m in (fixed, moving))
        window = None if window is None else cv2.resize(window.astype(np.float32), size, interpolation=cv2.INTER_AREA)
        return scaled(ecc(fixed, moving, scaled(a, f), tuple(b * f for b in blurs), window), 1 / f)
    # ECC's warp maps the template's (fixed's) pixels to the input's (moving's): the inverse of ``a``
    w = invert(a).astype(np.float32)
    mask = None if window is None else (window > 0).astype(np.uint8)
    for sigma in blurs:
        k = int(2 * round(3 * sigma) + 1)
        f_ = cv2.GaussianBlur(fixed.astype(np.float32), (k, k), sigma)
        m = cv2.GaussianBlur(moving.astype(np.float32), (k, k), sigma)
        try:
            _, w = cv2.findTransformECC(f_, m, w, cv2.MOTION_AFFINE, ECC_CRITERIA, mask, 1)
        except cv2.error:  # no convergence at this blur (a flat window, a degenerate step)
            continue
    return invert(w)


def iou(a: np.ndarray, b: np.ndarray) -> float:
    a, b = a > 0.5, b > 0.5
    union = np.logical_or(a, b).sum()
    return float(np.logical_and(a, b).sum() / union) if union else 1.0


def points_moved(a: np.ndarray, b: np.ndarray, points: np.ndarray) -> float:
    """The largest distance (px) between the images of ``points`` under two affines."""
    pa = points @ a[:, :2].T + a[:, 2]
    pb = points @ b[:, :2].T + b[:, 2]
    return float(np.abs(pa - pb).max())


def register_stroke(
    fixed: np.ndarray, stroke: np.ndarray, median_px: np.ndarray, a: np.ndarray, others: np.ndarray
) -> tuple[np.ndarray, bool]:
    """A stroke's own affine from the global ``a``, matched against the ink the other strokes (``others``,
    registered) do not explain; kept where the whole glyph then explains the ink better and no point
    of the stroke's median moves more than ``MAX_STROKE_SHIFT``."""
    placed = warp(stroke, a) > 0.5
    theirs = (others > 0.5) & ~placed  # ink already explained by another stroke: not this one's to take
    radius = max(6, int(0.06 * WORK))
    window = cv2.dilate(placed.astype(np.uint8), np.ones((2 * radius + 1, 2 * radius + 1), np.uint8)) & ~theirs
    if window.sum() < 16:
        return a, False
    own = ecc(fixed * window, stroke, a, STROKE_BLURS, window, f=STROKE_SCALE)
    if points_moved(own, a, median_px) > MAX_STROKE_SHIFT * WORK:
        return a, False
    before = iou(np.maximum(others, placed), fixed)
    after = iou(np.maximum(others, warp(stroke, own)), fixed)
    return (own, True) if after > before + 1e-4 else (a, False)


# ---- segmentation --------------------------------------------------------------------------------------
def segment(ink: np.ndarray, placed: list[np.ndarray]) -> np.ndarray:
    """(K, S, S) {0, 1}: each ink pixel to every stroke whose registered outline holds it, else to the
    nearest registered stroke."""
    inside = np.stack([p > 0.5 for p in placed])
    # distance of every pixel to each registered stroke's outline (0 inside it)
    dist = np.stack([cv2.distanceTransform((~m).astype(np.uint8), cv2.DIST_L2, 3) for m in inside])
    nearest = dist.argmin(axis=0)
    unclaimed = ~inside.any(axis=0)
    out = np.zeros(inside.shape, np.uint8)
    for k in range(len(placed)):
        out[k] = (ink > 0) & (inside[k] | (unclaimed & (nearest == k)))
        if not out[k].any() and ink.any():
            # registered off the ink (a font's dot or short stroke stands elsewhere than the data's) and
            # nobody's nearest: the ink closest to its outline, within OWN_REACH px further, is its own too
            reach = dist[k][ink > 0].min() + OWN_REACH
            out[k] = (ink > 0) & (dist[k] <= reach)
    return out


# ---- the whole ------------------------------------------------------------------------------------------
def global_affine(fixed: np.ndarray, glyph: np.ndarray) -> np.ndarray:
    """The data's glyph onto the image's ink: ECC from the bounding boxes' affine, coarse to fine, and the
    fine passes alone from the same start; the estimate whose glyph overlaps the ink best is kept (the
    boxes' own included).  ECC's full affine can slide into a squeezed glyph on a part of the ink (a
    口 at the left of 呷 or 喔 pulls the whole glyph onto it), which the overlap tells at once."""
    start = bbox_affine(glyph, fixed)
    coarse = ecc(fixed, glyph, start, BLURS[:2], f=0.25)  # the coarse passes on few pixels
    candidates = [start, ecc(fixed, glyph, coarse, BLURS[2:]), ecc(fixed, glyph, start, BLURS[2:])]
    return max(candidates, key=lambda a: iou(warp(glyph, a), fixed))


def register_glyph(ink: np.ndarray, strokes: DataStrokes) -> tuple[Registration, list[np.ndarray], np.ndarray]:
    """(the registration, each stroke's outline in the image's box, the image's ink in its box)."""
    masks = strokes.reference(WORK).numpy()
    medians = [m * WORK for m in strokes.medians()]
    glyph = masks.max(axis=0)
    box = character_box(ink, glyph)
    fixed = (resample_box(ink, box) >= 0.5).astype(np.float32)
    if not fixed.any():
        raise CharacterError("the image's ink vanished in its character box (a single dot?)")
    a = global_affine(fixed, glyph)
    at_global = [warp(m, a) for m in masks]
    own = [
        register_stroke(fixed, m, med, a, np.maximum.reduce([p for j, p in enumerate(at_global) if j != k] or [0 * m]))
        for k, (m, med) in enumerate(zip(masks, medians))
    ]
    placed = [warp(m, w) for m, (w, _) in zip(masks, own)]
    reg = Registration(box, a, [w for w, _ in own], iou(np.maximum.reduce(placed), fixed), [k for _, k in own])
    return reg, placed, fixed


def box_point(uv: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Points (N, 2) of the data's character box in [0, 1] through ``a`` (pixel indices at WORK, centres
    at i + 0.5) into the image's character box in [0, 1]."""
    px = uv * WORK - 0.5
    return (px @ a[:, :2].T + a[:, 2] + 0.5) / WORK


def image_strokes(gray: np.ndarray, char: str, ink_is_dark: bool, source: Path | None = None) -> ImageStrokes:
    """A character image (uint8 gray) cut into the built-in data's strokes of ``char``."""
    strokes = character_strokes(char)
    ink = character_ink(gray, ink_is_dark)
    if not ink.any():
        raise CharacterError(f"no ink in {source or 'the image'} after binarisation (empty image; wrong invert?)")
    if ink.mean() > 0.6:
        raise CharacterError(f"{source or 'the image'} is mostly ink after binarisation (no paper: wrong invert?)")
    reg, placed, fixed = register_glyph(ink, strokes)
    cut = segment(fixed, placed)
    medians = [box_point(med, w) for med, w in zip(strokes.medians(), reg.strokes)]
    where = Path(source) if source is not None else Path(char)
    return ImageStrokes(
        folder=where,
        files=[where] * len(strokes.types),
        types=strokes.types,
        ink=cut,
        medians=[m.astype(np.float32) for m in medians],
        registration=reg,
        char=char,
        image_shape=tuple(gray.shape[:2]),
    )


def in_image_frame(written: np.ndarray, strokes: ImageStrokes) -> np.ndarray:
    """(R, R) {0, 1} ink written in the image's character box -> uint8 dark on white, in the input
    image's own frame and pixel size (to score against the input with any measure)."""
    x0, y0, side = strokes.registration.box
    s = side / written.shape[0]
    h, w = strokes.image_shape
    # pixel centres, as resample_box: box pixel i (centre i + 0.5) is image coordinate x0 + (i + 0.5) * s
    m = np.array([[s, 0.0, x0 + 0.5 * s - 0.5], [0.0, s, y0 + 0.5 * s - 0.5]])
    ink = cv2.warpAffine(written.astype(np.float32), m, (w, h), flags=cv2.INTER_LINEAR)
    return np.where(ink >= 0.5, 0, 255).astype(np.uint8)
