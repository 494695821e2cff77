"""An initial guess of a stroke's waypoints from its image alone: skeleton -> ordered path -> waypoints.

The image is thinned to a one-pixel skeleton (Zhang & Suen 1984, batched in torch), the skeleton's
longest geodesic path (two breadth-first searches over its 8-connected pixels: the farthest pixel
from anywhere is one end, the farthest from that end the other) is taken as the stroke's centre
line, resampled by arc length to the waypoints, and each waypoint's press depth read from the
distance transform (the local half-width) through the inverse width law.  The writing direction
cannot be told from a binary image; the fitter starts from both.
"""

from __future__ import annotations

from collections import deque

import cv2
import numpy as np
import torch
import torch.nn.functional as F

__all__ = ["thin", "longest_path", "initial_waypoints", "distance_to_ink"]


def _neighbours(img: torch.Tensor) -> list[torch.Tensor]:
    """P2..P9 of Zhang-Suen (N, NE, E, SE, S, SW, W, NW) for every pixel of (B, H, W)."""
    p = F.pad(img[:, None], (1, 1, 1, 1))[:, 0]
    h, w = img.shape[1:]
    at = lambda dy, dx: p[:, 1 + dy : 1 + dy + h, 1 + dx : 1 + dx + w]  # noqa: E731
    return [at(-1, 0), at(-1, 1), at(0, 1), at(1, 1), at(1, 0), at(1, -1), at(0, -1), at(-1, -1)]


def thin(images: torch.Tensor, max_iterations: int = 100) -> torch.Tensor:
    """(B, H, W) binary -> (B, H, W) bool one-pixel skeletons (Zhang-Suen thinning)."""
    img = (images > 0.5).to(torch.uint8)
    for _ in range(max_iterations):
        changed = False
        for first in (True, False):
            n = _neighbours(img)
            count = sum(n)
            ring = n + n[:1]
            transitions = sum(((a == 0) & (b == 1)).to(torch.uint8) for a, b in zip(ring[:-1], ring[1:]))
            p2, p4, p6, p8 = n[0], n[2], n[4], n[6]
            if first:
                c1, c2 = p2 * p4 * p6, p4 * p6 * p8
            else:
                c1, c2 = p2 * p4 * p8, p2 * p6 * p8
            remove = (img == 1) & (count >= 2) & (count <= 6) & (transitions == 1) & (c1 == 0) & (c2 == 0)
            if bool(remove.any()):
                img = img & ~remove
                changed = True
        if not changed:
            break
    return img.bool()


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


def distance_to_ink(images: torch.Tensor) -> torch.Tensor:
    """(B, 1, H, W) binary -> (B, 1, H, W) Euclidean distance from each pixel centre to the nearest ink
    pixel centre, in image units (1 = the image's side); 0 on the ink."""
    out = []
    for img in images[:, 0].cpu().numpy():
        paper = (img < 0.5).astype(np.uint8)
        out.append(cv2.distanceTransform(paper, cv2.DIST_L2, cv2.DIST_MASK_PRECISE) / img.shape[-1])
    return torch.from_numpy(np.stack(out).astype(np.float32))[:, None].to(images.device)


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
