"""An initial guess of a stroke's waypoints from its image alone: skeleton -> ordered path -> waypoints.

The image is thinned to a one-pixel skeleton (Zhang & Suen 1984, batched in torch), the skeleton's
longest geodesic path (two breadth-first searches over its 8-connected pixels: the farthest pixel
from anywhere is one end, the farthest from that end the other) is taken as the stroke's centre
line, resampled by arc length to the waypoints, and each waypoint's press depth read from the
distance transform (the local half-width) through the inverse width law.  The writing direction
cannot be told from a binary image; the fitter starts from both.
"""

from __future__ import annotations

import functools
from collections import deque

import cv2
import numpy as np
import torch
import torch.nn.functional as F

from envs.kernels.thinning import thinning_kernel
from envs.warp_bridge import as_warp, launch

__all__ = [
    "thin",
    "longest_path",
    "initial_waypoints",
    "distance_to_ink",
    "exact_distance_transform",
    "thin_checked",
    "thin_fixed",
]


# the 3x3 neighbourhood as one byte: bit i is Zhang-Suen's P(i + 2), the neighbour at _NEIGHBOURS[i] (dy, dx):
# N, NE, E, SE, S, SW, W, NW
_NEIGHBOURS = ((-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1))


def _neighbourhood_codes(img: torch.Tensor) -> torch.Tensor:
    """(B, H, W) uint8 {0, 1} -> (B, H, W) uint8 neighbourhood bytes (shifted slices or-ed together: eight
    times faster than a one-channel convolution on the CPU)."""
    padded = F.pad(img, (1, 1, 1, 1))
    h, w = img.shape[1:]
    code = torch.zeros_like(img)
    for bit, (dy, dx) in enumerate(_NEIGHBOURS):
        code |= padded[:, 1 + dy : 1 + dy + h, 1 + dx : 1 + dx + w] << bit
    return code


def _removal_tables() -> torch.Tensor:
    """(2, 256) bool: whether Zhang-Suen's first / second sub-iteration removes an ink pixel of each
    neighbourhood byte (2 <= B <= 6 neighbours, one 0->1 transition around it, and the sub-iteration's
    two products of P2, P4, P6, P8 zero)."""
    table = torch.zeros(2, 256, dtype=torch.bool)
    for code in range(256):
        p = [(code >> i) & 1 for i in range(8)]  # P2..P9
        count = sum(p)
        transitions = sum(1 for i in range(8) if p[i] == 0 and p[(i + 1) % 8] == 1)
        p2, p4, p6, p8 = p[0], p[2], p[4], p[6]
        if 2 <= count <= 6 and transitions == 1:
            table[0, code] = p2 * p4 * p6 == 0 and p4 * p6 * p8 == 0
            table[1, code] = p2 * p4 * p8 == 0 and p2 * p6 * p8 == 0
    return table


_REMOVES = _removal_tables()


@functools.lru_cache(maxsize=None)
def _removal_tables_on(device: torch.device, dtype: torch.dtype = torch.bool) -> torch.Tensor:
    """The removal tables on ``device`` (bool for the torch passes, uint8 as Warp's kernel reads them),
    copied once (a copy from the host inside a CUDA graph's capture is not allowed; the first, eager
    iteration makes it)."""
    return _REMOVES.to(device=device, dtype=dtype)


def _thinning_pass(img: torch.Tensor, removes: torch.Tensor, sub: int) -> torch.Tensor:
    """(B, H, W) uint8 {0, 1} -> the pixels sub-iteration ``sub`` removes, (B, H, W) bool."""
    return removes[sub][_neighbourhood_codes(img).long()] & (img > 0)


def thin(images: torch.Tensor, max_iterations: int = 100) -> torch.Tensor:
    """(B, H, W) binary -> (B, H, W) bool one-pixel skeletons (Zhang-Suen thinning, one table look-up of
    each pixel's neighbourhood a sub-iteration), stopping once an iteration removes nothing."""
    img = (images > 0.5).to(torch.uint8)
    removes = _removal_tables_on(img.device)
    for _ in range(max_iterations if img.numel() else 0):
        changed = False
        for sub in (0, 1):
            remove = _thinning_pass(img, removes, sub)
            if bool(remove.any()):
                img, changed = img.masked_fill(remove, 0), True
        if not changed:
            break
    return img > 0


def thin_fixed(images: torch.Tensor, iterations: int) -> tuple[torch.Tensor, torch.Tensor]:
    """``thin`` in a fixed number of iterations, with no host test (a GPU never waits for it and a CUDA
    graph replays it), one Warp launch a sub-iteration (``envs.kernels.thinning``): ``iterations``, then
    one more whose change says whether each image had settled.  The (B, H, W) skeletons and (B,) whether
    each settled (once settled, every further iteration is a no-op, so a settled skeleton is ``thin``'s)."""
    img = (images > 0.5).to(torch.uint8).contiguous()
    if img.numel() == 0:
        return img > 0, torch.ones(len(img), dtype=torch.bool, device=img.device)
    buffers = [img, torch.empty_like(img)]
    changed = torch.zeros(len(img), dtype=torch.int32, device=img.device)
    removes = as_warp(_removal_tables_on(img.device, torch.uint8))
    flags = as_warp(changed)
    wrapped = [as_warp(t) for t in buffers]
    for step in range(2 * iterations + 2):  # the last iteration's two passes only test whether it settled
        if step == 2 * iterations:
            changed.zero_()
        launch(
            thinning_kernel(),
            img.shape,
            [wrapped[step % 2], removes, step % 2, wrapped[1 - step % 2], flags],
            img.device,
        )
    return buffers[0] > 0, changed == 0


def thin_checked(images: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(B, H, W) binary -> the skeletons and (B,) whether each settled.  On the CPU ``thin`` (to the end:
    all settled); elsewhere ``thin_fixed`` in ``ceil(max(H, W) / 2) + 1`` iterations (a filled square
    settles in half its side; a stroke far sooner), for the caller to check with its other flags."""
    if images.device.type == "cpu":
        skeletons = thin(images)
        return skeletons, torch.ones(len(skeletons), dtype=torch.bool)
    return thin_fixed(images, (max(images.shape[-2:]) + 1) // 2 + 1)


def _bfs(start: int, adjacency: list[list[int]]) -> tuple[np.ndarray, np.ndarray]:
    dist = np.full(len(adjacency), -1)
    parent = np.full(len(adjacency), -1)
    dist[start] = 0
    queue = deque([start])
    while queue:
        i = queue.popleft()
        for j in adjacency[i]:
            if dist[j] < 0:
                dist[j] = dist[i] + 1
                parent[j] = i
                queue.append(j)
    return dist, parent


def longest_path(skeleton: np.ndarray) -> np.ndarray:
    """(H, W) bool skeleton -> (L, 2) pixel coordinates (x, y) along its longest geodesic path."""
    ys, xs = np.nonzero(skeleton)
    if len(xs) == 0:
        raise ValueError("the skeleton is empty (no ink)")
    index = -np.ones(skeleton.shape, int)
    index[ys, xs] = np.arange(len(xs))
    h, w = skeleton.shape
    adjacency = []
    for y, x in zip(ys, xs):
        row = []
        for dy in (-1, 0, 1):
            for dx in (-1, 0, 1):
                yy, xx = y + dy, x + dx
                if (dy or dx) and 0 <= yy < h and 0 <= xx < w and index[yy, xx] >= 0:
                    row.append(int(index[yy, xx]))
        adjacency.append(row)
    # start in the largest connected piece (thinning can leave specks beside the stroke)
    dist, _ = _bfs(0, adjacency)
    seen, best, best_size = dist >= 0, 0, int((dist >= 0).sum())
    while not seen.all():
        s = int(np.argmin(seen))
        d, _ = _bfs(s, adjacency)
        if int((d >= 0).sum()) > best_size:
            best, best_size = s, int((d >= 0).sum())
        seen |= d >= 0
    d0, _ = _bfs(best, adjacency)
    a = int(np.argmax(d0))
    da, parent = _bfs(a, adjacency)
    b = int(np.argmax(da))
    path = [b]
    while path[-1] != a:
        path.append(int(parent[path[-1]]))
    order = np.array(path[::-1])
    return np.stack([xs[order], ys[order]], axis=1).astype(np.float64)


def _resample(points: np.ndarray, n: int) -> np.ndarray:
    if len(points) == 1:
        return np.repeat(points, n, axis=0)
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    s = np.linspace(0.0, cum[-1], n)
    return np.stack([np.interp(s, cum, points[:, k]) for k in range(points.shape[1])], axis=1)


_NO_INK = 2.0**64  # OpenCV's distance where an image holds no ink at all (every pixel paper)


def exact_distance_transform(ink: torch.Tensor, chunk_elements: int = 1 << 24) -> torch.Tensor:
    """(B, H, W) bool -> (B, H, W) float32 Euclidean distance in pixels from each pixel centre to the
    nearest ink pixel centre, exact, in torch on the images' device (OpenCV's DIST_MASK_PRECISE, which is
    exact too, on the host).  Separable: each row's distance to its nearest ink (two running maxima), then
    each column's minimum of dy^2 + that^2 over the rows; ``chunk_elements`` bounds the (b, H, H, W) step."""
    b, h, w = ink.shape
    x = torch.arange(w, device=ink.device, dtype=torch.float32)
    far = float(2 * (h + w))  # farther than any pixel of the image: a row without ink
    left = torch.where(ink, x, -far).cummax(-1).values
    right = -torch.where(ink, -x, -far).flip(-1).cummax(-1).values.flip(-1)
    row = torch.minimum(x - left, right - x).clamp(max=far)
    y = torch.arange(h, device=ink.device, dtype=torch.float32)
    dy2 = (y[:, None] - y[None, :]).square()[None, :, :, None]  # (1, H out, H in, 1)
    step = max(1, chunk_elements // max(h * h * w, 1))
    out = torch.cat([(dy2 + row[i : i + step, None].square()).amin(2) for i in range(0, b, step)]).sqrt()
    return torch.where(ink.flatten(1).any(1)[:, None, None], out, torch.full_like(out, _NO_INK))


def distance_to_ink(images: torch.Tensor) -> torch.Tensor:
    """(B, 1, H, W) binary -> (B, 1, H, W) Euclidean distance from each pixel centre to the nearest ink
    pixel centre, in image units (1 = the image's side); 0 on the ink.  On the host OpenCV's; on a GPU the
    same exact transform in torch (``exact_distance_transform``), so a GPU's states never leave it."""
    size = images.shape[-1]
    if images.device.type != "cpu":
        return exact_distance_transform(images[:, 0] > 0.5)[:, None] / size
    out = []
    for img in images[:, 0].numpy():
        paper = (img < 0.5).astype(np.uint8)
        out.append(cv2.distanceTransform(paper, cv2.DIST_L2, cv2.DIST_MASK_PRECISE) / size)
    return torch.from_numpy(np.stack(out).astype(np.float32))[:, None]


def initial_waypoints(
    images: torch.Tensor, n_waypoints: int, r_min: float, r_max: float
) -> tuple[torch.Tensor, torch.Tensor]:
    """(B, 1, H, W) binary strokes -> (B, n, 3) waypoints (u, v, z) in [0, 1] along each skeleton, and
    the (B, H, W) skeletons.  u, v are pixel centres in image units; z inverts the width law at the
    local half-width (the distance from the skeleton to the paper)."""
    size = images.shape[-1]
    skeletons = thin(images[:, 0].cpu())
    out = np.zeros((len(images), n_waypoints, 3), np.float64)
    for i, (img, skel) in enumerate(zip(images[:, 0].cpu().numpy(), skeletons.numpy())):
        line = _resample(longest_path(skel), n_waypoints)
        inside = cv2.distanceTransform((img > 0.5).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
        xi = np.clip(np.rint(line[:, 0]).astype(int), 0, size - 1)
        yi = np.clip(np.rint(line[:, 1]).astype(int), 0, size - 1)
        radius = np.maximum(inside[yi, xi] - 0.5, 0.5) / size
        out[i, :, 0] = (line[:, 0] + 0.5) / size
        out[i, :, 1] = (line[:, 1] + 0.5) / size
        out[i, :, 2] = (radius - r_min) / (r_max - r_min)
    return torch.from_numpy(out).float().clamp(0.0, 1.0), skeletons
