"""Outline flattening, the image frame, rasterisation and the distance-transform half-width.

Image frame (shared with the robot): u is the column coordinate (left -> right), v the row
coordinate (top -> bottom), both in [0, 1] over the whole image; pixel (row r, col c) of an HxW
image covers u in [c/W, (c+1)/W] and v in [r/H, (r+1)/H].  A source point (x, y) of the 1024 box
(y up, top edge 900) maps to the character box as u = x/1024, v = (900 - y)/1024.
"""

from __future__ import annotations

import cv2
import numpy as np

from calligraphy.data.records import StrokeRecords

NORMALISATIONS = ("crop", "char_box")
CURVE_SAMPLES = 16  # points per Bézier segment: chord error < 0.1 px even for a crop-scaled dot at 1024 px
_SHIFT = 4  # fractional bits for cv2.fillPoly, so polygon vertices keep sub-pixel positions
CHUNK = 2048  # Bézier segments evaluated at once by flatten


def flatten(records: StrokeRecords, idxs: np.ndarray, k: int = CURVE_SAMPLES) -> list[list[np.ndarray]]:
    """Outlines of strokes ``idxs`` as polygons (one per subpath), in the char-box (u, v) frame.

    Vectorised over all commands of the selection: every Q and C segment is sampled at t = j/k,
    j = 1..k (t = 0 is the previous command's end point), M and L contribute their one point.
    """
    idxs = np.asarray(idxs, np.int64)
    po, co = records.path_offsets, records.coord_offsets
    starts, ends = po[idxs].astype(np.int64), po[idxs + 1].astype(np.int64)
    lens = ends - starts
    cmd_idx = np.repeat(starts - np.cumsum(lens) + lens, lens) + np.arange(lens.sum())
    cmds = records.path_cmds[cmd_idx]
    pts = records.path_coords.astype(np.float64) / 2.0  # half units -> font units
    # end point of each command (Z has none; its slot is never read as a start point)
    n_pts = co[cmd_idx + 1] - co[cmd_idx]
    end = pts[np.maximum(co[cmd_idx] + n_pts - 1, 0)]
    start = np.roll(end, 1, axis=0)  # previous command's end; first command of a stroke is always M

    counts = np.select([(cmds == ord("M")) | (cmds == ord("L")), (cmds == ord("Q")) | (cmds == ord("C"))], [1, k], 0)
    out_pos = np.cumsum(counts) - counts
    flat = np.empty((counts.sum(), 2), np.float64)
    one = counts == 1
    flat[out_pos[one]] = end[one]
    t = (np.arange(1, k + 1) / k)[None, :, None]
    for code, order in ((ord("Q"), 2), (ord("C"), 3)):
        # in chunks: the same arithmetic, element by element, with temporaries that stay in the cache (the
        # whole data's 700,000 segments at once made 180 MB arrays, most of the time spent faulting their pages)
        of_code = np.nonzero(cmds == code)[0]
        for at in range(0, len(of_code), CHUNK):
            sel = of_code[at : at + CHUNK]
            c = co[cmd_idx[sel]]
            p0, p1, p2 = start[sel][:, None], pts[c][:, None], pts[c + 1][:, None]
            if order == 2:
                curve = (1 - t) ** 2 * p0 + 2 * (1 - t) * t * p1 + t**2 * p2
            else:
                p3 = pts[c + 2][:, None]
                curve = (1 - t) ** 3 * p0 + 3 * (1 - t) ** 2 * t * p1 + 3 * (1 - t) * t**2 * p2 + t**3 * p3
            flat[(out_pos[sel][:, None] + np.arange(k)[None]).ravel()] = curve.reshape(-1, 2)
    uv = np.empty_like(flat)
    uv[:, 0] = flat[:, 0] / 1024.0
    uv[:, 1] = (900.0 - flat[:, 1]) / 1024.0

    # a subpath runs from its M to the next M, of its stroke or of the next one (each stroke starts with one),
    # the last to the end: found for every stroke at once, a per-stroke search took most of a large selection's time
    m = np.nonzero(cmds == ord("M"))[0]
    begin = out_pos[m]
    finish = np.append(begin[1:], len(flat))
    owner = np.searchsorted(np.cumsum(lens) - lens, m, side="right") - 1
    polys: list[list[np.ndarray]] = [[] for _ in range(len(idxs))]
    for s, a, b in zip(owner.tolist(), begin.tolist(), finish.tolist()):
        if b - a >= 3:
            polys[s].append(uv[a:b])
    return polys


def normalising_transform(polys: list[np.ndarray], normalisation: str, margin: float) -> tuple[float, float, float]:
    """(scale, du, dv) of the similarity u' = scale*u + du (same for v) for one stroke."""
    if normalisation == "char_box":
        return 1.0, 0.0, 0.0
    if normalisation != "crop":
        raise ValueError(f"unknown normalisation {normalisation!r}; expected one of {NORMALISATIONS}")
    allp = np.concatenate(polys)
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    side = float(max(hi - lo))
    scale = (1.0 - 2.0 * margin) / max(side, 1e-9)
    centre = (lo + hi) / 2.0
    return scale, 0.5 - scale * float(centre[0]), 0.5 - scale * float(centre[1])


def rasterise(polys: list[np.ndarray], resolution: int, supersample: int = 8, binary: bool = True) -> np.ndarray:
    """Polygons in the normalised frame -> (res, res) float32 image, 1 = ink.

    Filled at ``supersample`` times the resolution, area-averaged down, then binarised at 0.5 (or
    the coverage fraction returned when ``binary`` is False).
    """
    big = resolution * supersample
    canvas = np.zeros((big, big), np.uint8)
    # cv2 puts integer coordinate c at the centre of pixel c, i.e. at u*big - 0.5
    pts = [np.round((p * big - 0.5) * (1 << _SHIFT)).astype(np.int32) for p in polys]
    cv2.fillPoly(canvas, pts, 255, lineType=cv2.LINE_8, shift=_SHIFT)
    small = cv2.resize(canvas, (resolution, resolution), interpolation=cv2.INTER_AREA).astype(np.float32) / 255.0
    return (small >= 0.5).astype(np.float32) if binary else small


def resample_polyline(points: np.ndarray, n: int) -> np.ndarray:
    """(M, 2) polyline -> (n, 2) points evenly spaced by arc length, end points kept."""
    points = np.asarray(points, np.float64)
    if len(points) == 1:
        return np.repeat(points, n, axis=0)
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] <= 0:
        return np.repeat(points[:1], n, axis=0)
    target = np.linspace(0.0, s[-1], n)
    return np.stack([np.interp(target, s, points[:, 0]), np.interp(target, s, points[:, 1])], axis=1)


def half_widths_at(mask: np.ndarray, points_uv: np.ndarray, radius: float) -> np.ndarray:
    """Local half-width of the ink in ``mask`` near each point, in normalised units.

    The distance transform gives each ink pixel its distance to the nearest paper pixel centre
    (half a pixel more than the distance to the edge); the maximum within ``radius`` (normalised)
    of a point reads the stroke's half-width even where the median sits off the centre line.
    """
    res = mask.shape[0]
    dist = cv2.distanceTransform(mask.astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    rad_px = max(radius * res, 1.0)
    r = int(np.ceil(rad_px))
    oy, ox = np.mgrid[-r : r + 1, -r : r + 1]
    keep = ox**2 + oy**2 <= rad_px**2
    oy, ox = oy[keep], ox[keep]
    col = np.floor(points_uv[:, 0] * res).astype(np.int64)
    row = np.floor(points_uv[:, 1] * res).astype(np.int64)
    rr = np.clip(row[:, None] + oy[None], 0, res - 1)
    cc = np.clip(col[:, None] + ox[None], 0, res - 1)
    d = dist[rr, cc].max(axis=1)
    return np.maximum(d - 0.5, 0.0) / res
