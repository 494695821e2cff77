"""The brush-ink rasteriser: two Warp kernels, one over (batch, capsule), one over (batch, y, x).

The brush footprint is swept along the dense tip path.  Between consecutive samples the swept disc
is the convex hull of two circles (an "uneven capsule"), so coverage is continuous however sparse
the samples.  For the teardrop brush each sample also carries a tail: a cone from the disc to a thin
tip trailing opposite to the motion, which gives strokes the pointed entry of a Kai brush.  Ink is a
smooth step of the signed distance (soft edges, width ``edge`` in image units), so the same field can
be differentiated later; ``ink >= 0.5`` is exactly ``distance <= 0`` (the binarised paper path).

Why two kernels: every pixel of a stroke meets the same 2S - 1 capsules, so what depends on the
capsule alone (its axis, 1 / |axis|^2, the hull's cone, a culling box) is computed once per capsule
by ``brush_capsules`` instead of once per pixel; ``brush_ink`` is then a loop of multiply-adds with
one square root per capsule that is near the pixel.
"""

import warp as wp

# One capsule, as ``brush_ink`` reads it: a (2), axis b - a (2), ra, rb, 1 / h, cx, dr, h (h = |b - a|^2,
# cx = sqrt(h - dr^2)), then its culling box x0, y0, x1, y1 (grown by the larger radius and half the
# soft edge; an empty box, x0 > x1, for a capsule that leaves no ink).
CAPSULE_FIELDS = 14
capsule = wp.types.vector(length=CAPSULE_FIELDS, dtype=wp.float32)


@wp.func
def trailing(path: wp.array2d(dtype=wp.vec3), b: int, s: int) -> wp.vec2:
    """Unit vector opposite to the motion at sample s (central differences; a standing brush falls back to
    the stroke's overall heading), as ``envs.path.trailing_directions``."""
    n = path.shape[1]
    ahead = path[b, wp.min(s + 1, n - 1)]
    behind = path[b, wp.max(s - 1, 0)]
    m = wp.vec2(ahead[0] - behind[0], ahead[1] - behind[1])
    if wp.length(m) <= 1.0e-9:
        last = path[b, n - 1]
        first = path[b, 0]
        m = wp.vec2(last[0] - first[0], last[1] - first[1])
    return -m / wp.max(wp.length(m), 1.0e-9)


@wp.func
def make_capsule(a: wp.vec2, bpt: wp.vec2, ra: float, rb: float, grow: float) -> capsule:
    c = capsule()
    pb = bpt - a
    h = wp.dot(pb, pb)
    dr = ra - rb
    c[0] = a[0]
    c[1] = a[1]
    c[2] = pb[0]
    c[3] = pb[1]
    c[4] = ra
    c[5] = rb
    c[6] = 1.0 / wp.max(h, 1.0e-30)
    c[7] = wp.sqrt(wp.max(h - dr * dr, 0.0))
    c[8] = dr
    c[9] = h
    r = wp.max(ra, rb) + grow
    c[10] = wp.min(a[0], bpt[0]) - r
    c[11] = wp.min(a[1], bpt[1]) - r
    c[12] = wp.max(a[0], bpt[0]) + r
    c[13] = wp.max(a[1], bpt[1]) + r
    return c


@wp.func
def no_capsule() -> capsule:
    c = capsule()
    c[10] = 1.0
    c[12] = -1.0  # x0 > x1: every pixel is outside the box
    return c


@wp.kernel
def brush_capsules(
    path: wp.array2d(dtype=wp.vec3),  # (B, S): u, v in [0, 1] image units, radius (<= 0: lifted)
    tail_length: float,  # tail length / radius (0: plain disc)
    tail_tip: float,  # tail tip radius / radius
    pad: float,  # half the soft-edge width
    caps: wp.array2d(dtype=capsule),  # (B, 2S - 1) out: S - 1 segments, then S tails
):
    b, k = wp.tid()
    n = path.shape[1]
    if k < n - 1:  # the hull swept between samples k and k + 1
        cs = path[b, k]
        cn = path[b, k + 1]
        if cs[2] > 0.0 or cn[2] > 0.0:
            # a lifted end (radius <= 0) is a point: the hull tapers to it
            caps[b, k] = make_capsule(wp.vec2(cs[0], cs[1]), wp.vec2(cn[0], cn[1]), wp.max(cs[2], 0.0), wp.max(cn[2], 0.0), pad)
        else:
            caps[b, k] = no_capsule()
        return
    s = k - (n - 1)  # the tail of sample s
    cs = path[b, s]
    ra = cs[2]
    if tail_length > 0.0 and ra > 0.0:
        a = wp.vec2(cs[0], cs[1])
        tip = a + trailing(path, b, s) * (tail_length * ra)
        caps[b, k] = make_capsule(a, tip, ra, tail_tip * ra, pad)
    else:
        caps[b, k] = no_capsule()


@wp.func
def capsule_distance(p: wp.vec2, c: capsule) -> float:
    """Signed distance to the convex hull of circle (a, ra) and circle (b, rb) (after I. Quilez)."""
    pa = wp.vec2(p[0] - c[0], p[1] - c[1])
    ra = c[4]
    rb = c[5]
    h = c[9]
    dr = c[8]
    if h <= dr * dr + 1.0e-12:
        # one circle holds the other (or the two coincide): the hull is the bigger circle
        pbp = wp.vec2(pa[0] - c[2], pa[1] - c[3])
        return wp.min(wp.length(pa) - ra, wp.length(pbp) - rb)
    inv_h = c[6]
    cx = c[7]
    qx = wp.abs(pa[0] * c[3] - pa[1] * c[2]) * inv_h
    qy = (pa[0] * c[2] + pa[1] * c[3]) * inv_h
    kk = cx * qy - dr * qx
    nn = qx * qx + qy * qy
    if kk < 0.0:
        return wp.sqrt(h * nn) - ra
    if kk > cx:
        return wp.sqrt(wp.max(h * (nn + 1.0 - 2.0 * qy), 0.0)) - rb
    return cx * qx + dr * qy - ra


@wp.kernel
def brush_ink(
    caps: wp.array2d(dtype=capsule),  # (B, K) from brush_capsules
    bbox: wp.array2d(dtype=float),  # (B, 4): u0, v0, u1, v1 of everything the brush may touch
    edge: float,  # soft-edge width in image units
    ink: wp.array3d(dtype=float),  # (B, H, W) out
):
    b, y, x = wp.tid()
    height = ink.shape[1]
    width = ink.shape[2]
    p = wp.vec2((float(x) + 0.5) / float(width), (float(y) + 0.5) / float(height))
    pad = 0.5 * edge
    if p[0] < bbox[b, 0] - pad or p[0] > bbox[b, 2] + pad or p[1] < bbox[b, 1] - pad or p[1] > bbox[b, 3] + pad:
        ink[b, y, x] = 0.0
        return
    d = float(1.0e9)
    for k in range(caps.shape[1]):
        # once d <= -pad the ink is exactly 1 (the smooth step is clamped) and a min can only lower d,
        # so no later capsule can change this pixel
        if d <= -pad:
            break
        c = caps[b, k]
        if p[0] >= c[10] and p[0] <= c[12] and p[1] >= c[11] and p[1] <= c[13]:
            d = wp.min(d, capsule_distance(p, c))
    t = wp.clamp(0.5 - d / edge, 0.0, 1.0)
    ink[b, y, x] = t * t * (3.0 - 2.0 * t)
