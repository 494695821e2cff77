"""The brush-ink rasteriser: a Warp kernel over (batch, y, x).

The brush footprint is swept along the dense tip path.  Between consecutive samples the swept disc
is the convex hull of two circles (an "uneven capsule"), so coverage is continuous however sparse
the samples.  For the teardrop brush each sample also carries a tail: a cone from the disc to a thin
tip trailing opposite to the motion, which gives strokes the pointed entry of a Kai brush.  Ink is a
smooth step of the signed distance (soft edges, width ``edge`` in image units), so the same field can
be differentiated later; ``ink >= 0.5`` is exactly ``distance <= 0`` (the binarised paper path).
"""

import warp as wp


@wp.func
def uneven_capsule(p: wp.vec2, a: wp.vec2, b: wp.vec2, ra: float, rb: float) -> float:
    """Signed distance to the convex hull of circle (a, ra) and circle (b, rb) (after I. Quilez)."""
    pb = b - a
    h = wp.dot(pb, pb)
    dr = ra - rb
    if h <= dr * dr + 1.0e-12:
        # one circle holds the other (or the two coincide): the hull is the bigger circle
        return wp.min(wp.length(p - a) - ra, wp.length(p - b) - rb)
    pa = p - a
    q = wp.vec2(wp.abs(pa[0] * pb[1] - pa[1] * pb[0]), wp.dot(pa, pb)) / h
    c = wp.vec2(wp.sqrt(h - dr * dr), dr)
    k = c[0] * q[1] - c[1] * q[0]
    m = wp.dot(c, q)
    n = wp.dot(q, q)
    if k < 0.0:
        return wp.sqrt(h * n) - ra
    if k > c[0]:
        return wp.sqrt(wp.max(h * (n + 1.0 - 2.0 * q[1]), 0.0)) - rb
    return m - ra


@wp.func
def far_from(p: wp.vec2, a: wp.vec2, b: wp.vec2, r: float) -> bool:
    """Cheap cull: is ``p`` outside the segment's bounding box grown by ``r``?"""
    return (
        p[0] < wp.min(a[0], b[0]) - r
        or p[0] > wp.max(a[0], b[0]) + r
        or p[1] < wp.min(a[1], b[1]) - r
        or p[1] > wp.max(a[1], b[1]) + r
    )


@wp.kernel
def brush_ink(
    path: wp.array2d(dtype=wp.vec3),  # (B, S): u, v in [0, 1] image units, radius (<= 0: lifted)
    trail: wp.array2d(dtype=wp.vec2),  # (B, S): unit vector opposite to the motion
    bbox: wp.array2d(dtype=float),  # (B, 4): u0, v0, u1, v1 of everything the brush may touch
    tail_length: float,  # tail length / radius (0: plain disc)
    tail_tip: float,  # tail tip radius / radius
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
    n = path.shape[1]
    d = float(1.0e9)
    for s in range(n):
        cs = path[b, s]
        a = wp.vec2(cs[0], cs[1])
        ra = cs[2]
        if s + 1 < n:
            cn = path[b, s + 1]
            rb = cn[2]
            if ra > 0.0 or rb > 0.0:
                bpt = wp.vec2(cn[0], cn[1])
                # a lifted end (radius <= 0) is a point: the hull tapers to it
                if not far_from(p, a, bpt, wp.max(ra, rb) + pad):
                    d = wp.min(d, uneven_capsule(p, a, bpt, wp.max(ra, 0.0), wp.max(rb, 0.0)))
        if tail_length > 0.0 and ra > 0.0:
            tip = a + trail[b, s] * (tail_length * ra)
            if not far_from(p, a, tip, ra + pad):
                d = wp.min(d, uneven_capsule(p, a, tip, ra, tail_tip * ra))
    t = wp.clamp(0.5 - d / edge, 0.0, 1.0)
    ink[b, y, x] = t * t * (3.0 - 2.0 * t)
