"""The brush-ink rasteriser: Warp kernels over (batch, capsule) and (batch, y, x), with their gradient.

The brush footprint is swept along the dense tip path.  Between consecutive samples the swept disc
is the convex hull of two circles (an "uneven capsule"), so coverage is continuous however sparse
the samples.  For the teardrop brush each sample also carries a tail: a cone from the disc to a thin
tip trailing opposite to the motion, which gives strokes the pointed entry of a Kai brush.  Ink is a
smooth step of the signed distance (soft edges, width ``edge`` in image units), so the field has a
gradient; ``ink >= 0.5`` is exactly ``distance <= 0`` (the binarised paper path).

Why three forward kernels: every pixel of a stroke meets the same 2S - 1 capsules, so what depends on
the capsule alone (its axis, 1 / |axis|^2, the hull's cone, a culling box) is computed once per
capsule by ``brush_capsules`` instead of once per pixel.  Most capsules are far from most pixels:
``brush_tiles`` cuts the image into tiles (``BrushConfig.tile_px``) and records, per tile, the list
of the capsules whose box reaches it (up to ``TILE_LIST`` of them, in index order) and the index
ranges of those segments and tails, so that ``brush_ink``, a loop of multiply-adds with one square
root per capsule near the pixel, visits only the listed ones (or, for a tile that more reach, the
ranges).  A range holds every capsule between the first and the last that reach the tile, and a
path that comes back near a tile reaches it with capsules far apart: on random strokes a 4 x 4
tile's ranges hold twice the capsules that reach it.  The culling is exact: a skipped capsule would
have failed the per-pixel box test (same comparisons, same order), so the ink is bit for bit that of
the full loop (``BrushConfig.tile_px = (0, 0)`` runs the full loop).  A ``brush_ink`` thread inks a
group of pixels of a tile row (``envs.brush.PIXEL_GROUP``, per device): a capsule near them is read once for the group, and
each pixel still meets the capsules in the same order with the same arithmetic.

The brush in blocks (``brush_block_kernel``, ``BrushConfig.ink_launch``) does the same in one
kernel: a thread block per stroke computes the stroke's capsules into shared memory, records per warp
cell of pixels the capsules that reach it (bits in shared memory), and inks the image from there.  The
same capsules in the same order meet the same tests, so the ink is again that of the full loop.

The gradient (``envs.brush.render`` when the path requires grad).  A pixel's distance is the minimum
over capsules, found by a loop that stops early; neither a data-dependent loop nor its early exit
has a generated adjoint.  We keep the hard minimum, so the forward ink is the same pixels, and
differentiate it exactly where it is differentiable: the gradient of a minimum is the gradient of
its arg-min.  ``brush_ink`` records the arg-min capsule of every pixel in the soft band (where the
smooth step is neither 0 nor 1; elsewhere the ink is flat and its gradient is 0, which is also why
the early exit, taken only once the ink is saturated, loses nothing); ``brush_ink_at`` recomputes
that one capsule's distance in straight-line code, whose Warp adjoint carries d ink to d capsule;
``brush_capsules``' adjoint carries it on to the path.  A smooth minimum (log-sum-exp with a
temperature) was the alternative: it would blur the ink itself and change the paper's pixels, and
its gradient leaks to capsules far from the pixel.  The price of the hard minimum: at the rare
pixels where two capsules tie, the gradient is that of one of them (a one-sided derivative).

One set of kernels per scalar type: float32 for the robot, float64 for finite-difference checks.
"""

import functools
from types import SimpleNamespace

import warp as wp

# One capsule, as ``brush_ink`` reads it: a (2), axis b - a (2), ra, rb, 1 / h, cx, dr, h (h = |b - a|^2,
# cx = sqrt(h - dr^2)), then its culling box x0, y0, x1, y1 (grown by the larger radius and half the
# soft edge; an empty box, x0 > x1, for a capsule that leaves no ink).
CAPSULE_FIELDS = 14
NO_CAPSULE = -1  # brush_ink's arg-min for a pixel whose ink is flat (0 or 1)
TILE_LIST = 32  # capsules a tile lists for brush_ink (int16 indices); a tile that more reach is visited by its ranges


@functools.cache
def brush_kernels(scalar, group: int) -> SimpleNamespace:
    """The brush kernels and types for one scalar type (wp.float32 or wp.float64), ``brush_ink`` inking
    ``group`` pixels per thread (``envs.brush.ink_kernels`` chooses it for the device)."""
    vec2 = wp.types.vector(length=2, dtype=scalar)
    vec3 = wp.types.vector(length=3, dtype=scalar)
    vec4 = wp.types.vector(length=4, dtype=scalar)
    vecg = wp.types.vector(length=group, dtype=scalar)  # one value per pixel of a thread's group
    vecgi = wp.types.vector(length=group, dtype=wp.int32)
    capsule = wp.types.vector(length=CAPSULE_FIELDS, dtype=scalar)

    @wp.func
    def trailing(path: wp.array2d(dtype=vec3), b: int, s: int) -> vec2:
        """Unit vector opposite to the motion at sample s (central differences; a standing brush falls back
        to the stroke's overall heading), as ``envs.path.trailing_directions``."""
        n = path.shape[1]
        ahead = path[b, wp.min(s + 1, n - 1)]
        behind = path[b, wp.max(s - 1, 0)]
        m = vec2(ahead[0] - behind[0], ahead[1] - behind[1])
        if wp.length(m) <= scalar(1.0e-9):
            last = path[b, n - 1]
            first = path[b, 0]
            m = vec2(last[0] - first[0], last[1] - first[1])
        return -m / wp.max(wp.length(m), scalar(1.0e-9))

    @wp.func
    def make_capsule(a: vec2, bpt: vec2, ra: scalar, rb: scalar, grow: scalar) -> capsule:
        pb = bpt - a
        h = wp.dot(pb, pb)
        dr = ra - rb
        r = wp.max(ra, rb) + grow
        return capsule(
            a[0],
            a[1],
            pb[0],
            pb[1],
            ra,
            rb,
            scalar(1.0) / wp.max(h, scalar(1.0e-30)),
            wp.sqrt(wp.max(h - dr * dr, scalar(0.0))),
            dr,
            h,
            wp.min(a[0], bpt[0]) - r,
            wp.min(a[1], bpt[1]) - r,
            wp.max(a[0], bpt[0]) + r,
            wp.max(a[1], bpt[1]) + r,
        )

    @wp.func
    def no_capsule() -> capsule:
        c = capsule()
        c[10] = scalar(1.0)
        c[12] = scalar(-1.0)  # x0 > x1: every pixel is outside the box
        return c

    @wp.func
    def capsule_of(
        path: wp.array2d(dtype=vec3), b: int, k: int, tail_length: scalar, tail_tip: scalar, pad: scalar
    ) -> capsule:
        """Capsule k of stroke b: the hull swept between samples k and k + 1 (k < S - 1), else the tail of
        sample k - (S - 1)."""
        n = path.shape[1]
        zero = scalar(0.0)
        if k < n - 1:  # the hull swept between samples k and k + 1
            cs = path[b, k]
            cn = path[b, k + 1]
            if cs[2] > zero or cn[2] > zero:
                # a lifted end (radius <= 0) is a point: the hull tapers to it
                return make_capsule(
                    vec2(cs[0], cs[1]), vec2(cn[0], cn[1]), wp.max(cs[2], zero), wp.max(cn[2], zero), pad
                )
            return no_capsule()
        s = k - (n - 1)  # the tail of sample s
        cs = path[b, s]
        ra = cs[2]
        if tail_length > zero and ra > zero:
            a = vec2(cs[0], cs[1])
            tip = a + trailing(path, b, s) * (tail_length * ra)
            return make_capsule(a, tip, ra, tail_tip * ra, pad)
        return no_capsule()

    @wp.kernel(module="unique")
    def brush_capsules(
        path: wp.array2d(dtype=vec3),  # (B, S): u, v in [0, 1] image units, radius (<= 0: lifted)
        tail_length: scalar,  # tail length / radius (0: plain disc)
        tail_tip: scalar,  # tail tip radius / radius
        pad: scalar,  # half the soft-edge width
        caps: wp.array2d(dtype=capsule),  # (B, 2S - 1) out: S - 1 segments, then S tails
    ):
        b, k = wp.tid()
        caps[b, k] = capsule_of(path, b, k, tail_length, tail_tip, pad)

    @wp.func
    def capsule_distance(p: vec2, c: capsule) -> scalar:
        """Signed distance to the convex hull of circle (a, ra) and circle (b, rb) (after I. Quilez)."""
        pa = vec2(p[0] - c[0], p[1] - c[1])
        ra = c[4]
        rb = c[5]
        h = c[9]
        dr = c[8]
        if h <= dr * dr + scalar(1.0e-12):
            # one circle holds the other (or the two coincide): the hull is the bigger circle
            pbp = vec2(pa[0] - c[2], pa[1] - c[3])
            return wp.min(wp.length(pa) - ra, wp.length(pbp) - rb)
        inv_h = c[6]
        cx = c[7]
        qx = wp.abs(pa[0] * c[3] - pa[1] * c[2]) * inv_h
        qy = (pa[0] * c[2] + pa[1] * c[3]) * inv_h
        kk = cx * qy - dr * qx
        nn = qx * qx + qy * qy
        if kk < scalar(0.0):
            return wp.sqrt(h * nn) - ra
        if kk > cx:
            return wp.sqrt(wp.max(h * (nn + scalar(1.0) - scalar(2.0) * qy), scalar(0.0))) - rb
        return cx * qx + dr * qy - ra

    @wp.func
    def pixel_centre(x: int, y: int, width: int, height: int) -> vec2:
        return vec2((scalar(x) + scalar(0.5)) / scalar(width), (scalar(y) + scalar(0.5)) / scalar(height))

    @wp.func
    def smooth_step(d: scalar, edge: scalar) -> scalar:
        t = wp.clamp(scalar(0.5) - d / edge, scalar(0.0), scalar(1.0))
        return t * t * (scalar(3.0) - scalar(2.0) * t)

    @wp.func
    def reaches(box: vec4, x0: int, y0: int, w: int, h: int, width: int, height: int) -> bool:
        """Whether a culling box (x0, y0, x1, y1) holds one of the pixel centres of the w x h pixels from
        (x0, y0), clipped to the image: brush_ink's per-pixel comparisons against their extreme centres."""
        lo = pixel_centre(x0, y0, width, height)
        hi = pixel_centre(wp.min(x0 + w, width) - 1, wp.min(y0 + h, height) - 1, width, height)
        return box[0] <= hi[0] and box[2] >= lo[0] and box[1] <= hi[1] and box[3] >= lo[1]

    @wp.kernel(module="unique", enable_backward=False)  # a culling structure: it has no gradient
    def brush_tiles(
        boxes: wp.array2d(dtype=vec4),  # (B, K) the capsules' culling boxes (fields 10-13, a strided view)
        n_segments: int,  # S - 1
        tile_w: int,  # tile size in pixels
        tile_h: int,
        width: int,
        height: int,
        ranges: wp.array3d(dtype=wp.vec4i),  # (B, TY, TX) out: first, last segment; first, last tail
        lists: wp.array3d(dtype=wp.int16),  # (B, TY * TX, L) out: the first L capsules that reach the tile
        counts: wp.array3d(dtype=wp.int32),  # (B, TY, TX) out: how many capsules reach the tile (> L: use the ranges)
    ):
        """For each tile of pixels, the capsules whose culling box reaches one of its pixel centres: their
        list in index order and the index ranges of those segments and tails.  A capsule not listed (or
        outside the ranges) fails ``brush_ink``'s box test at every pixel of the tile, so skipping it
        changes no pixel: the ink is bit for bit that of the full loop."""
        b, ty, tx = wp.tid()
        t = ty * ranges.shape[2] + tx
        n = int(0)
        x0 = tx * tile_w
        y0 = ty * tile_h
        s_lo = int(boxes.shape[1])
        s_hi = int(-1)
        t_lo = int(boxes.shape[1])
        t_hi = int(-1)
        for k in range(boxes.shape[1]):
            if reaches(boxes[b, k], x0, y0, tile_w, tile_h, width, height):
                if n < lists.shape[2]:
                    lists[b, t, n] = wp.int16(k)
                n += 1
                if k < n_segments:
                    s_lo = wp.min(s_lo, k)
                    s_hi = k
                else:
                    t_lo = wp.min(t_lo, k)
                    t_hi = k
        ranges[b, ty, tx] = wp.vec4i(s_lo, s_hi, t_lo, t_hi)
        counts[b, ty, tx] = n

    @wp.kernel(module="unique", enable_backward=False)  # its gradient is brush_ink_at's (module docstring)
    def brush_ink(
        caps: wp.array2d(dtype=capsule),  # (B, K) from brush_capsules
        boxes: wp.array2d(dtype=vec4),  # (B, K) their culling boxes (fields 10-13 of caps, a strided view)
        ranges: wp.array3d(dtype=wp.vec4i),  # (B, TY, TX) from brush_tiles
        lists: wp.array3d(dtype=wp.int16),  # (B, TY * TX, L) from brush_tiles; L = 0: the ranges alone (the full loop)
        counts: wp.array3d(dtype=wp.int32),  # (B, TY, TX) from brush_tiles (unread when L = 0)
        tile_w: int,  # tile size in pixels (ranges' tiling)
        tile_h: int,
        bbox: wp.array2d(dtype=scalar),  # (B, 4): u0, v0, u1, v1 of everything the brush may touch
        edge: scalar,  # soft-edge width in image units
        ink: wp.array3d(dtype=scalar),  # (B, H, W) out
        image: wp.array3d(
            dtype=scalar
        ),  # (B, H, W) out: the binarised ink (1 where ink >= 0.5, else 0); shape (0, 0, 0): skip
        arg: wp.array3d(dtype=wp.int32),  # (B, H, W) out: the arg-min capsule in the soft band; shape (0, 0, 0): skip
    ):
        # Launched over (B, tiles, groups of a tile): a thread inks `group` consecutive pixels of one
        # tile row, so that a capsule's box and fields are read once for the group and its vertical box
        # test is shared (on the CPU four pixels are a third faster than one); consecutive threads
        # are one tile's groups, so a GPU warp covers a compact block that shares one capsule list.
        # Each pixel meets the same capsules in the same order with the same arithmetic as a loop of
        # its own, so the ink and the arg-min are those of the full loop, bit for bit.
        b, t, i = wp.tid()
        tiles_x = ranges.shape[2]
        tx = t % tiles_x
        ty = t / tiles_x
        groups_x = (tile_w + group - 1) / group
        gx = (i % groups_x) * group  # the group's first column within its tile
        x0 = tx * tile_w + gx
        y = ty * tile_h + i / groups_x
        if x0 >= ink.shape[2] or y >= ink.shape[1]:
            return  # a partial tile at the image's edge
        record = arg.shape[0] > 0
        py = pixel_centre(x0, y, ink.shape[2], ink.shape[1])[1]
        pad = scalar(0.5) * edge
        px = vecg()
        inside = vecgi()  # 1: a pixel of this group inside the stroke's box (elsewhere the ink is 0)
        n_live = int(0)
        row_in = py >= bbox[b, 1] - pad and py <= bbox[b, 3] + pad
        for j in range(group):
            px[j] = pixel_centre(x0 + j, y, ink.shape[2], ink.shape[1])[0]
            ok = gx + j < tile_w and x0 + j < ink.shape[2]  # a narrow tile's or the image's last group is partial
            if ok and row_in and px[j] >= bbox[b, 0] - pad and px[j] <= bbox[b, 2] + pad:
                inside[j] = 1
                n_live += 1
        live = vecgi(inside)  # still to be inked: inside, and its ink not yet saturated (a copy)
        d = vecg()
        best = vecgi()
        for j in range(group):
            d[j] = scalar(1.0e9)
            best[j] = NO_CAPSULE
        if n_live > 0:
            # the tile's capsules in index order, segments then tails (the order of the full loop, so ties
            # resolve alike): its list, or the two index ranges for a tile that more capsules reach
            r = ranges[b, ty, tx]
            n_seg = wp.max(r[1] - r[0] + 1, 0)
            total = n_seg + wp.max(r[3] - r[2] + 1, 0)
            listed = False
            if lists.shape[2] > 0:
                if counts[b, ty, tx] <= lists.shape[2]:
                    listed = True
                    total = counts[b, ty, tx]
            for m in range(total):  # the m-th capsule the tile visits
                if n_live == 0:
                    break
                k = r[2] + m - n_seg
                if listed:
                    k = int(lists[b, t, m])
                elif m < n_seg:
                    k = r[0] + m
                box = boxes[b, k]  # four numbers: the whole capsule is read only for a pixel inside its box
                if py >= box[1] and py <= box[3] and px[0] <= box[2] and px[group - 1] >= box[0]:
                    c = caps[b, k]
                    for j in range(group):
                        if live[j] == 1 and px[j] >= box[0] and px[j] <= box[2]:
                            dk = capsule_distance(vec2(px[j], py), c)
                            if dk < d[j]:
                                d[j] = dk
                                best[j] = k
                            # once d <= -pad the ink is exactly 1 (the smooth step is clamped) and a min
                            # can only lower d, so no later capsule can change this pixel
                            if d[j] <= -pad:
                                live[j] = 0
                                n_live -= 1
        binarise = image.shape[0] > 0  # the paper's binary image in the same pass: one read of the ink fewer
        for j in range(group):
            if gx + j < tile_w and x0 + j < ink.shape[2]:
                v = wp.where(inside[j] == 1, smooth_step(d[j], edge), scalar(0.0))
                ink[b, y, x0 + j] = v
                if binarise:
                    image[b, y, x0 + j] = wp.where(v >= scalar(0.5), scalar(1.0), scalar(0.0))
                if record:
                    # only the soft band has a gradient: outside it the smooth step is clamped flat
                    arg[b, y, x0 + j] = wp.where(inside[j] == 1 and d[j] > -pad and d[j] < pad, best[j], NO_CAPSULE)

    @wp.kernel(module="unique")
    def brush_ink_at(
        caps: wp.array2d(dtype=capsule),  # (B, K)
        arg: wp.array3d(dtype=wp.int32),  # (B, H, W) from brush_ink
        edge: scalar,
        ink: wp.array3d(dtype=scalar),  # (B, H, W) out: the soft-band pixels' ink, from their arg-min capsule
    ):
        """Straight-line twin of ``brush_ink`` for the soft band: its Warp adjoint is d ink / d capsule."""
        b, y, x = wp.tid()
        k = arg[b, y, x]
        if k >= 0:
            p = pixel_centre(x, y, ink.shape[2], ink.shape[1])
            ink[b, y, x] = smooth_step(capsule_distance(p, caps[b, k]), edge)

    return SimpleNamespace(
        scalar=scalar,
        vec2=vec2,
        vec3=vec3,
        vec4=vec4,
        vecg=vecg,
        vecgi=vecgi,
        capsule=capsule,
        group=group,
        brush_capsules=brush_capsules,
        brush_tiles=brush_tiles,
        brush_ink=brush_ink,
        brush_ink_at=brush_ink_at,
        capsule_of=capsule_of,
        capsule_distance=capsule_distance,
        pixel_centre=pixel_centre,
        smooth_step=smooth_step,
        reaches=reaches,
    )


WARP_SIZE = 32  # threads that a GPU runs in lock step
BLOCK_SHARED_BYTES = 48 * 1024  # the shared memory a CUDA block may hold without opting in to more


def block_cells(group: int) -> tuple:
    """A warp cell of ``brush_ink_blocks``: (groups wide, rows), about 8 pixels wide, 32 threads."""
    cell_w = max(1, 8 // group)
    return cell_w, WARP_SIZE // cell_w


def ceil_div(a: int, b: int) -> int:
    return -(-a // b)


def block_mask_words(group: int, n_capsules: int, size: int) -> tuple:
    """``brush_ink_blocks``' capsule masks: words a cell (a bit per capsule), and words for all the warp
    cells of a ``size`` x ``size`` image."""
    cell_w, cell_h = block_cells(group)
    words = ceil_div(n_capsules, 32)
    return words, ceil_div(ceil_div(size, group), cell_w) * ceil_div(size, cell_h) * words


def block_shared_bytes(scalar_bytes: int, group: int, n_capsules: int, size: int) -> int:
    """The shared memory of ``brush_ink_blocks`` for one stroke: its capsules, their boxes, the cells' masks."""
    return n_capsules * (CAPSULE_FIELDS + 4) * scalar_bytes + block_mask_words(group, n_capsules, size)[1] * 4


@functools.cache
def brush_block_kernel(scalar, group: int, n_capsules: int, size: int):
    """The brush in blocks: a thread block per stroke (``wp.launch_tiled`` over B) computes the stroke's
    ``n_capsules`` capsules into shared memory (``brush_capsules``' arithmetic, a capsule per thread;
    written out too where the gradient needs them) and inks its ``size`` x ``size`` image from there,
    a group of ``group`` pixels of a row per thread.

    Culling by warp cells: the 32 threads of a warp ink one compact cell of pixels (``cell_w`` groups
    by 32 / ``cell_w`` rows).  The block first records, per cell, which capsules' boxes reach one of
    its pixel centres (``brush_tiles``' test, as bits of ``MASK_WORDS`` words in shared memory), and a
    group visits only those, in index order, through the same box test as the full loop: a capsule
    left out fails that test at every pixel of the cell, so the ink and the arg-min are the full loop's
    (bit for bit on the CPU).

    Why: the tiled kernel's thread waits on a chain of global reads per capsule (list entry, box,
    capsule), and the capsules and the tiles cost a kernel each; here one kernel goes from the path to
    the ink, a capsule read is a shared-memory broadcast to the warp, and the culling is a few words of
    shared memory.  On a CPU a block is one thread (Warp's CPU tile semantics), so the same code inks a
    stroke per thread.  Shared memory is sized when compiled, hence a kernel per capsule count and size.
    """
    k = brush_kernels(scalar, group)
    capsule, vec2, vec3, vec4, vecg, vecgi = k.capsule, k.vec2, k.vec3, k.vec4, k.vecg, k.vecgi
    capsule_of, capsule_distance, pixel_centre, smooth_step, reaches = (
        k.capsule_of,
        k.capsule_distance,
        k.pixel_centre,
        k.smooth_step,
        k.reaches,
    )
    cell_w, cell_h = block_cells(group)
    MASK_WORDS, mask_length = block_mask_words(group, n_capsules, size)

    @wp.kernel(
        module="unique", enable_backward=False
    )  # its gradient is brush_ink_at's and brush_capsules' (module docstring)
    def brush_ink_blocks(
        path: wp.array2d(dtype=vec3),  # (B, S): u, v, radius, as brush_capsules takes it; 2S - 1 = n_capsules
        tail_length: scalar,  # tail length / radius (0: plain disc)
        tail_tip: scalar,  # tail tip radius / radius
        bbox: wp.array2d(dtype=scalar),  # (B, 4): u0, v0, u1, v1 of everything the brush may touch
        edge: scalar,  # soft-edge width in image units
        ink: wp.array3d(dtype=scalar),  # (B, H, W) out
        image: wp.array3d(dtype=scalar),  # (B, H, W) out: the binarised ink; shape (0, 0, 0): skip
        arg: wp.array3d(dtype=wp.int32),  # (B, H, W) out: the arg-min capsule in the soft band; shape (0, 0, 0): skip
        caps: wp.array2d(dtype=capsule),  # (B, n_capsules) out: the capsules, for the gradient; shape (0, 0): skip
    ):
        b, lane = wp.tid()
        pad = scalar(0.5) * edge
        shared_caps = wp.tile_zeros(shape=n_capsules, dtype=capsule, storage="shared")
        shared_boxes = wp.tile_zeros(shape=n_capsules, dtype=vec4, storage="shared")
        for first in range(0, n_capsules, wp.block_dim()):  # a capsule per thread (every thread takes part)
            m = first + lane
            c = capsule()
            if m < n_capsules:
                c = capsule_of(path, b, m, tail_length, tail_tip, pad)
                if caps.shape[0] > 0:
                    caps[b, m] = c
            wp.tile_scatter_masked(shared_caps, m, c, m < n_capsules)
            wp.tile_scatter_masked(shared_boxes, m, vec4(c[10], c[11], c[12], c[13]), m < n_capsules)
        width = ink.shape[2]
        height = ink.shape[1]
        record = arg.shape[0] > 0
        binarise = image.shape[0] > 0
        groups_x = (width + group - 1) / group
        cells_x = (groups_x + cell_w - 1) / cell_w
        n_cells = cells_x * ((height + cell_h - 1) / cell_h)
        slots = n_cells * WARP_SIZE
        # per warp cell, the capsules whose box reaches one of its pixel centres, as bits of MASK_WORDS words
        # (brush_tiles' test for the cell): a capsule not set fails the box test at every pixel of the cell
        masks = wp.tile_zeros(shape=mask_length, dtype=wp.uint32, storage="shared")
        entries = n_cells * MASK_WORDS
        for first in range(0, entries, wp.block_dim()):
            e = first + lane
            bits = wp.uint32(0)
            if e < entries:
                cell = e / MASK_WORDS
                word = e % MASK_WORDS
                cx0 = (cell % cells_x) * cell_w * group
                cy0 = (cell / cells_x) * cell_h
                for i in range(32):
                    m = word * 32 + i
                    if m < n_capsules:
                        if reaches(shared_boxes[m], cx0, cy0, cell_w * group, cell_h, width, height):
                            bits = bits | (wp.uint32(1) << wp.uint32(i))
            wp.tile_scatter_masked(masks, e, bits, e < entries)
        for slot in range(lane, slots, wp.block_dim()):
            cell = slot / WARP_SIZE
            within = slot % WARP_SIZE
            x0 = ((cell % cells_x) * cell_w + within % cell_w) * group
            y = (cell / cells_x) * cell_h + within / cell_w
            if x0 < width and y < height:
                # brush_ink's per-group steps, kept inline in both kernels: as Warp functions returning the
                # group's state (distances, arg-min, live pixels) they made brush_ink 5-8% slower on the CPU
                py = pixel_centre(x0, y, width, height)[1]
                px = vecg()
                inside = vecgi()
                n_live = int(0)
                row_in = py >= bbox[b, 1] - pad and py <= bbox[b, 3] + pad
                for j in range(group):
                    px[j] = pixel_centre(x0 + j, y, width, height)[0]
                    if x0 + j < width and row_in and px[j] >= bbox[b, 0] - pad and px[j] <= bbox[b, 2] + pad:
                        inside[j] = 1
                        n_live += 1
                live = vecgi(inside)
                d = vecg()
                best = vecgi()
                for j in range(group):
                    d[j] = scalar(1.0e9)
                    best[j] = NO_CAPSULE
                for w in range(MASK_WORDS):
                    bits = masks[cell * MASK_WORDS + w]
                    while bits != wp.uint32(0) and n_live > 0:  # the set bits in index order
                        low = bits & (~bits + wp.uint32(1))
                        bits = bits ^ low
                        m = w * 32 + wp.bit_count(low - wp.uint32(1))
                        box = shared_boxes[m]
                        if py >= box[1] and py <= box[3] and px[0] <= box[2] and px[group - 1] >= box[0]:
                            c = shared_caps[m]
                            for j in range(group):
                                if live[j] == 1 and px[j] >= box[0] and px[j] <= box[2]:
                                    dk = capsule_distance(vec2(px[j], py), c)
                                    if dk < d[j]:
                                        d[j] = dk
                                        best[j] = m
                                    if d[j] <= -pad:
                                        live[j] = 0
                                        n_live -= 1
                for j in range(group):
                    if x0 + j < width:
                        v = wp.where(inside[j] == 1, smooth_step(d[j], edge), scalar(0.0))
                        ink[b, y, x0 + j] = v
                        if binarise:
                            image[b, y, x0 + j] = wp.where(v >= scalar(0.5), scalar(1.0), scalar(0.0))
                        if record:
                            arg[b, y, x0 + j] = wp.where(
                                inside[j] == 1 and d[j] > -pad and d[j] < pad, best[j], NO_CAPSULE
                            )

    return brush_ink_blocks
