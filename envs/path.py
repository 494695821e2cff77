"""Dense brush paths through the actor's waypoints.

A real arm does not jump between the six waypoints: its controller interpolates.  The default is a
Catmull-Rom spline, which passes through every waypoint with a continuous tangent (the smooth motion
of a writing hand); ``linear`` gives straight segments (the ceiling measured in design.md).
"""

from __future__ import annotations

import torch

from envs.config import INTERPOLATIONS


def dense_path(
    waypoints: torch.Tensor, samples_per_segment: int = 8, interpolation: str = "catmull_rom"
) -> torch.Tensor:
    """(B, N, D) waypoints -> (B, (N - 1) * samples_per_segment + 1, D) points, waypoints included."""
    if interpolation not in INTERPOLATIONS:
        raise ValueError(f"unknown interpolation {interpolation!r}; expected one of {INTERPOLATIONS}")
    if waypoints.dim() != 3 or waypoints.shape[1] < 2:
        raise ValueError(f"waypoints must be (batch, n >= 2, dims), got {tuple(waypoints.shape)}")
    if samples_per_segment < 1:
        raise ValueError("samples_per_segment must be >= 1")
    b, n, d = waypoints.shape
    t = torch.arange(samples_per_segment, device=waypoints.device, dtype=waypoints.dtype) / samples_per_segment
    p1, p2 = waypoints[:, :-1], waypoints[:, 1:]  # (B, N-1, D)
    if interpolation == "linear":
        seg = p1[:, :, None] + (p2 - p1)[:, :, None] * t[None, None, :, None]
    else:
        # end tangents from mirrored phantom points, so the curve starts and ends heading at its neighbour
        first = 2 * waypoints[:, :1] - waypoints[:, 1:2]
        last = 2 * waypoints[:, -1:] - waypoints[:, -2:-1]
        ext = torch.cat([first, waypoints, last], dim=1)
        p0, p3 = ext[:, :-3], ext[:, 3:]
        t1 = t[None, None, :, None]
        t2, t3 = t1 * t1, t1 * t1 * t1
        seg = 0.5 * (
            (2 * p1)[:, :, None]
            + (p2 - p0)[:, :, None] * t1
            + (2 * p0 - 5 * p1 + 4 * p2 - p3)[:, :, None] * t2
            + (3 * p1 - p0 - 3 * p2 + p3)[:, :, None] * t3
        )
    dense = seg.reshape(b, (n - 1) * samples_per_segment, d)
    return torch.cat([dense, waypoints[:, -1:]], dim=1)


def trailing_directions(points: torch.Tensor, eps: float = 1e-9) -> torch.Tensor:
    """(B, S, 2) path -> (B, S, 2) unit vectors opposite to the motion (central differences)."""
    ahead = torch.cat([points[:, 1:], points[:, -1:]], dim=1)
    behind = torch.cat([points[:, :1], points[:, :-1]], dim=1)
    motion = ahead - behind
    norm = motion.norm(dim=-1, keepdim=True)
    # a standing brush (no motion) has no tail direction: fall back to the stroke's overall heading
    overall = (points[:, -1:] - points[:, :1]).expand_as(motion)
    motion = torch.where(norm > eps, motion, overall)
    return -motion / motion.norm(dim=-1, keepdim=True).clamp_min(eps)
