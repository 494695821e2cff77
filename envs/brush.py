"""The brush: its width law, its footprint, and the two renderers of the same ink field.

``render`` runs the Warp kernels (``envs.kernels.brush``) and is differentiable: when the path
requires grad, the backward pass runs the kernels' adjoints (the hard minimum differentiated through
its arg-min; see the kernels' docstring).  ``render_reference`` is the same mathematics in plain
torch broadcasting, used to test the kernels (and their gradient) and as the benchmark's baseline.
"""

from __future__ import annotations

from typing import NamedTuple

import torch

from envs import warp_bridge
from envs.config import SHAPES, BrushConfig  # noqa: F401  (the brush's settings, re-exported)
from envs.kernels.brush import (
    BLOCK_SHARED_BYTES,
    CAPSULE_FIELDS,
    TILE_LIST,
    block_shared_bytes,
    brush_block_kernel,
    brush_kernels,
)
from envs.path import trailing_directions


def stroke_inputs(tip: torch.Tensor, brush: BrushConfig):
    """(B, S, 3) tip path (u, v, z) -> kernel inputs: (u, v, radius) and the bounding box of everything the
    brush may touch (all -1 for a stroke that never touches the paper)."""
    uv = tip[..., :2]
    radius = brush.radius(tip[..., 2])
    path = warp_bridge.kernel_dtype(torch.cat([uv, radius[..., None]], dim=-1))
    reach = radius.clamp_min(0.0) * max(1.0, 1.0 + brush.tail)  # the tail sticks out past the disc
    lo = (uv - reach[..., None]).amin(dim=1)
    hi = (uv + reach[..., None]).amax(dim=1)
    touching = (radius > 0).any(dim=1, keepdim=True)
    bbox = torch.where(touching, torch.cat([lo, hi], dim=-1), torch.full_like(torch.cat([lo, hi], -1), -1.0))
    # the box only culls pixels whose ink is 0 whatever the path does nearby: no gradient through it
    return path, bbox.detach().to(path.dtype).contiguous()


def brush_inputs(tip: torch.Tensor, brush: BrushConfig):
    """The torch renderer's inputs: ``stroke_inputs`` and the trailing unit vectors."""
    path, bbox = stroke_inputs(tip, brush)
    return path, trailing_directions(path[..., :2]).contiguous(), bbox


def render(tip: torch.Tensor, brush: BrushConfig, size: int, binarised: bool = False):
    """(B, S, 3) tip path -> (B, size, size) ink in [0, 1] through the Warp kernels (differentiable);
    ``binarised``: (ink, image), the image ``(ink >= 0.5)`` as ink's dtype, written in the same kernel
    pass (no gradient)."""
    path, bbox = stroke_inputs(tip, brush)
    ink, image = _BrushInk.apply(path, bbox, brush, size, binarised)
    return (ink, image) if binarised else ink


def _vec4i():
    return warp_bridge.warp_module().vec4i


PIXEL_GROUP = {"cpu": 4, "cuda": 1}  # pixels per brush_ink thread: four share a capsule's reads on a CPU; a GPU
# is faster with one (H100: 5.3 against 5.8 ms at batch 65,536, BENCHMARKS.md), fewer registers per thread


def ink_kernels(dtype: torch.dtype, device: torch.device):
    """The brush kernels for tensors of ``dtype`` on ``device`` (``brush_ink``'s pixel group is the device's)."""
    return brush_kernels(warp_bridge.scalar_type(dtype), PIXEL_GROUP[torch.device(device).type])


# How the ink kernel is launched (``BrushConfig.ink_launch``): "blocks", a thread block per stroke that
# computes its capsules into shared memory and culls them per warp cell (brush_ink_blocks, one kernel);
# "tiles", brush_capsules, brush_tiles' capsule lists per tile, and a thread per pixel group (brush_ink).
# "auto" takes the device's faster one (BENCHMARKS.md, "The brush in blocks"): blocks on both.
AUTO_LAUNCH = {"cpu": "blocks", "cuda": "blocks"}
# pixels per brush_ink_blocks thread, and threads per stroke's block on a GPU (a CPU runs one lane a
# block): two pixels and 64 threads (H100, per-cell culling: 13.0 M strokes/s for the whole write at
# batch 65,536). A pixel and 32 threads is faster (13.8 M), but its CUDA build binarises some of the
# culling test's 65,536 strokes' pixels otherwise than the full loop (soft ink within rounding of 0.5;
# BENCHMARKS.md, "The brush in blocks"), which two pixels and 64 threads do not; four pixels on a CPU
BLOCK_GROUP = {"cpu": 4, "cuda": 2}
BLOCK_THREADS = 64


def block_sizes(brush: BrushConfig, device) -> tuple[int, int]:
    """(pixels a thread, threads a block) of ``brush_ink_blocks`` on ``device``: the brush's, else the device's."""
    dev = torch.device(device).type
    return brush.block_group or BLOCK_GROUP[dev], brush.block_threads or BLOCK_THREADS


def ink_launch(
    brush: BrushConfig, device: torch.device, samples: int | None = None, size: int | None = None, dtype=torch.float32
) -> str:
    """The launch ``brush`` asks for on ``device``: "tiles" or "blocks".  Given the path's ``samples`` and
    the image ``size``: "auto" falls back to tiles where a stroke's capsules and cell masks would not fit
    a block's shared memory (a large image), and "blocks" there is an error that says so."""
    dev = torch.device(device).type
    launch = AUTO_LAUNCH[dev] if brush.ink_launch == "auto" else brush.ink_launch
    if launch == "blocks" and samples is not None and size is not None:
        need = block_shared_bytes(torch.finfo(dtype).bits // 8, block_sizes(brush, dev)[0], 2 * samples - 1, size)
        if need > BLOCK_SHARED_BYTES:
            if brush.ink_launch == "auto":
                return "tiles"
            raise ValueError(
                f"brush ink_launch=blocks: a {size} x {size} image of {samples} path samples needs {need} bytes of shared "
                f"memory a stroke, more than a block's {BLOCK_SHARED_BYTES}; use ink_launch=tiles or auto"
            )
    return launch


def block_kernel(dtype: torch.dtype, group: int, n_capsules: int, size: int):
    """``brush_ink_blocks`` for ``group`` pixels a thread, ``n_capsules`` capsules a stroke and ``size`` x
    ``size`` images (shared memory is sized when compiled)."""
    return brush_block_kernel(warp_bridge.scalar_type(dtype), group, n_capsules, size)


def ink_blocks(path: torch.Tensor, bbox: torch.Tensor, brush: BrushConfig, edge: float, ink, image, arg, caps) -> None:
    """Launch ``brush_ink_blocks``: a block per stroke computes its capsules into shared memory and inks;
    ``image`` and ``arg`` of shape (0, 0, 0) and ``caps`` of shape (0, 0, CAPSULE_FIELDS) are not written."""
    dev = path.device
    k = ink_kernels(path.dtype, dev)
    group, threads = block_sizes(brush, dev)
    kernel = block_kernel(path.dtype, group, 2 * path.shape[1] - 1, ink.shape[-1])
    wrap = warp_bridge.as_warp
    inputs = [
        wrap(path, k.vec3),
        float(brush.tail),
        float(brush.tail_tip),
        wrap(bbox),
        edge,
        wrap(ink),
        wrap(image),
        wrap(arg),
        wrap(caps, k.capsule),
    ]
    warp_bridge.launch(kernel, dim=(path.shape[0],), inputs=inputs, device=dev, block_dim=threads)


class Tiles(NamedTuple):
    """``brush_tiles``' culling: per tile, its capsule index ranges, its list of capsules and their count
    (kernels' docstring), and the tile size in pixels."""

    ranges: torch.Tensor  # (B, TY, TX, 4) int32
    lists: torch.Tensor  # (B, TY * TX, TILE_LIST) int16; (B, 1, 0) for the full loop
    counts: torch.Tensor  # (B, TY, TX) int32
    size: tuple  # (width, height)


def _culling(k, caps: torch.Tensor, samples: int, tile_px: tuple, size: int) -> Tiles:
    """Per tile of ``tile_px`` (width, height) pixels, the capsules ``brush_ink`` visits; (0, 0): one
    tile, every capsule (the full loop)."""
    b, dev = caps.shape[0], caps.device
    tw, th = (min(t, size) for t in tile_px)
    if tw == 0 or (tw, th) == (size, size):
        full = torch.tensor([0, samples - 2, samples - 1, 2 * samples - 2], dtype=torch.int32, device=dev)
        no_list = torch.empty((b, 1, 0), dtype=torch.int16, device=dev)
        return Tiles(
            full.expand(b, 1, 1, 4).contiguous(),
            no_list,
            torch.zeros((b, 1, 1), dtype=torch.int32, device=dev),
            (size, size),
        )
    if 2 * samples - 1 > torch.iinfo(torch.int16).max:
        raise ValueError(
            f"the brush's tile lists index capsules as int16: {2 * samples - 1} capsules (2 x {samples} path samples - 1) are too many"
        )
    nx, ny = -(-size // tw), -(-size // th)
    tiles = Tiles(
        torch.empty((b, ny, nx, 4), dtype=torch.int32, device=dev),
        torch.empty((b, ny * nx, TILE_LIST), dtype=torch.int16, device=dev),
        torch.empty((b, ny, nx), dtype=torch.int32, device=dev),
        (tw, th),
    )
    wrap = warp_bridge.as_warp
    warp_bridge.launch(
        k.brush_tiles,
        dim=(b, ny, nx),
        inputs=[
            capsule_boxes(k, caps),
            samples - 1,
            tw,
            th,
            size,
            size,
            wrap(tiles.ranges, _vec4i()),
            wrap(tiles.lists),
            wrap(tiles.counts),
        ],
        device=dev,
    )
    return tiles


def capsule_boxes(k, caps: torch.Tensor):
    """The capsules' culling boxes (fields 10-13) as a strided Warp view of ``caps``, no copy: the loops
    that cull read four numbers per capsule, not all of them."""
    return warp_bridge.warp_module().from_torch(caps.detach()[..., 10:14], dtype=k.vec4)


def ink_launch_dim(k, tiles: Tiles) -> tuple:
    """``brush_ink``'s launch: (B, tiles, groups of a tile), a group being ``k.group`` pixels of one
    tile row and a tile's groups on consecutive threads."""
    b, ny, nx = tiles.ranges.shape[:3]
    tw, th = tiles.size
    return (b, ny * nx, th * -(-tw // k.group))


def capsule_inputs(k, path: torch.Tensor, brush: BrushConfig, edge: float, caps: torch.Tensor) -> list:
    """``brush_capsules``' arguments: the path (B, S, 3) in, the capsules (B, 2S - 1, CAPSULE_FIELDS) out."""
    wrap = warp_bridge.as_warp
    return [wrap(path, k.vec3), float(brush.tail), float(brush.tail_tip), 0.5 * edge, wrap(caps, k.capsule)]


def ink_inputs(k, caps, tiles: Tiles, bbox, edge: float, ink, arg, image=None) -> list:
    """``brush_ink``'s arguments: capsules, their culling (``_culling``), the stroke's box in;
    the ink (B, H, W) and, where shaped (B, H, W), the binarised image and each pixel's arg-min capsule out."""
    wrap = warp_bridge.as_warp
    culling = [wrap(tiles.ranges, _vec4i()), wrap(tiles.lists), wrap(tiles.counts), *tiles.size]
    image = ink.new_empty((0, 0, 0)) if image is None else image
    return [
        wrap(caps, k.capsule),
        capsule_boxes(k, caps),
        *culling,
        wrap(bbox),
        edge,
        wrap(ink),
        wrap(image),
        wrap(arg),
    ]


class _BrushInk(torch.autograd.Function):
    """path (B, S, 3: u, v, radius) -> ink (B, H, W) and, with ``binarised``, the binary image (B, H, W)
    (else an empty tensor); backward through the kernels' adjoints (the image has no gradient)."""

    @staticmethod
    def forward(ctx, path, bbox, brush: BrushConfig, size: int, binarised: bool):
        b, s = path.shape[:2]
        ink = torch.empty((b, size, size), device=path.device, dtype=path.dtype)
        image = torch.empty((b, size, size) if binarised else (0, 0, 0), device=path.device, dtype=path.dtype)
        ctx.mark_non_differentiable(image)
        if b == 0:
            return ink, image
        k = ink_kernels(path.dtype, path.device)
        edge = float(brush.edge_px / size)
        grad = ctx.needs_input_grad[0]
        arg = torch.empty((b, size, size) if grad else (0, 0, 0), device=path.device, dtype=torch.int32)
        blocks = (
            ink_launch(brush, path.device, s, size, path.dtype) == "blocks"
        )  # computes its capsules, kept only for the gradient
        n_caps = (b, 2 * s - 1) if grad or not blocks else (0, 0)
        caps = torch.empty((*n_caps, CAPSULE_FIELDS), device=path.device, dtype=path.dtype)
        if blocks:
            ink_blocks(path, bbox, brush, edge, ink, image, arg, caps)
        else:
            warp_bridge.launch(
                k.brush_capsules,
                dim=(b, 2 * s - 1),
                inputs=capsule_inputs(k, path, brush, edge, caps),
                device=path.device,
            )
            tiles = _culling(k, caps, s, brush.tile_px, size)
            inputs = ink_inputs(k, caps, tiles, bbox, edge, ink, arg, image)
            warp_bridge.launch(k.brush_ink, dim=ink_launch_dim(k, tiles), inputs=inputs, device=path.device)
        if grad:
            ctx.save_for_backward(path, caps, arg)
            ctx.brush, ctx.edge = brush, edge
        return ink, image

    @staticmethod
    def backward(ctx, grad_ink, grad_image):
        path, caps, arg = ctx.saved_tensors
        brush, edge = ctx.brush, ctx.edge
        k = ink_kernels(path.dtype, path.device)
        wrap = warp_bridge.as_warp
        b, s = path.shape[:2]
        grad_ink = grad_ink.to(path.dtype).contiguous()
        grad_caps = torch.zeros_like(caps)
        replay = torch.empty_like(grad_ink)  # brush_ink_at's own output, rewritten by the adjoint's replay
        warp_bridge.launch(
            k.brush_ink_at,
            dim=tuple(grad_ink.shape),
            inputs=[wrap(caps, k.capsule), wrap(arg), edge, wrap(replay)],
            adj_inputs=[wrap(grad_caps, k.capsule), None, 0.0, wrap(grad_ink)],
            device=path.device,
        )
        grad_path = torch.zeros_like(path)
        warp_bridge.launch(
            k.brush_capsules,
            dim=(b, 2 * s - 1),
            inputs=capsule_inputs(k, path, brush, edge, caps.clone()),
            adj_inputs=[wrap(grad_path, k.vec3), 0.0, 0.0, 0.0, wrap(grad_caps, k.capsule)],
            device=path.device,
        )
        return grad_path, None, None, None, None


def _uneven_capsule(p, a, b, ra, rb):
    """Torch twin of the kernel's ``uneven_capsule``; p (..., P, 2), a/b (..., K, 2), radii (..., K)."""
    pb = (b - a)[..., None, :, :]
    h = (pb * pb).sum(-1)
    dr = (ra - rb)[..., None, :]
    pa = p[..., :, None, :] - a[..., None, :, :]
    hs = h.clamp_min(1e-30)
    qx = (pa[..., 0] * pb[..., 1] - pa[..., 1] * pb[..., 0]).abs() / hs
    qy = (pa * pb).sum(-1) / hs
    cx = torch.sqrt((h - dr * dr).clamp_min(0.0))
    k = cx * qy - dr * qx
    m = cx * qx + dr * qy
    n = qx * qx + qy * qy
    rae, rbe = ra[..., None, :], rb[..., None, :]
    d_a = torch.sqrt(h * n) - rae
    d_b = torch.sqrt((h * (n + 1 - 2 * qy)).clamp_min(0.0)) - rbe
    d = torch.where(k < 0, d_a, torch.where(k > cx, d_b, m - rae))
    pbp = p[..., :, None, :] - b[..., None, :, :]
    nested = torch.minimum(pa.norm(dim=-1) - rae, pbp.norm(dim=-1) - rbe)
    return torch.where(h <= dr * dr + 1e-12, nested, d)


def render_reference(tip: torch.Tensor, brush: BrushConfig, size: int, binarised: bool = False, chunk: int = 256):
    """The same ink field as ``render`` in plain torch (no culling: every pixel meets every capsule);
    ``binarised``: (ink, image) as ``render`` gives them."""
    ink = _reference_ink(tip, brush, size, chunk)
    return (ink, (ink >= 0.5).to(ink.dtype)) if binarised else ink


def _reference_ink(tip: torch.Tensor, brush: BrushConfig, size: int, chunk: int) -> torch.Tensor:
    path, trail, _ = brush_inputs(tip, brush)
    pix = (torch.arange(size, device=path.device, dtype=path.dtype) + 0.5) / size
    gy, gx = torch.meshgrid(pix, pix, indexing="ij")
    p = torch.stack([gx, gy], dim=-1).reshape(-1, 2)
    edge = brush.edge_px / size
    out = []
    for start in range(0, path.shape[0], chunk):
        pt, tr = path[start : start + chunk], trail[start : start + chunk]
        uv, r = pt[..., :2], pt[..., 2]
        seg_ok = (r[:, :-1] > 0) | (r[:, 1:] > 0)
        d_seg = _uneven_capsule(p, uv[:, :-1], uv[:, 1:], r[:, :-1].clamp_min(0), r[:, 1:].clamp_min(0))
        d = torch.where(seg_ok[:, None, :], d_seg, torch.full_like(d_seg, 1e9)).amin(-1)
        if brush.tail > 0:
            tip_pt = uv + tr * (brush.tail * r)[..., None]
            d_tail = _uneven_capsule(p, uv, tip_pt, r.clamp_min(0), brush.tail_tip * r.clamp_min(0))
            d_tail = torch.where((r > 0)[:, None, :], d_tail, torch.full_like(d_tail, 1e9))
            d = torch.minimum(d, d_tail.amin(-1))
        t = (0.5 - d / edge).clamp(0, 1)
        out.append((t * t * (3 - 2 * t)).reshape(-1, size, size))
    if not out:
        return torch.empty((0, size, size), device=path.device)
    return torch.cat(out)
