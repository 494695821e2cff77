"""How close a written stroke is to a target image, as a loss with a gradient everywhere.

``fidelity_loss = (1 - soft IoU(ink, target)) + w * (chamfer terms)``: the soft IoU has a gradient
only where the ink's soft edge meets the target; the chamfer terms (the target's distance transform
sampled along the brush tip's path, and the distance of each skeleton pixel of the target to that
path) pull a stroke that is far off towards the ink and along its whole length.  The fitter
(``calligraphy.fit``) and the pathwise learner's fidelity reward (``calligraphy.learners.pathwise``) share it.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

__all__ = ["fidelity_loss", "skeleton_points", "soft_iou"]


def soft_iou(ink: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """(B, 1, H, W) soft ink in [0, 1] and targets -> (B,) intersection over union of the soft masks."""
    inter = (ink * target).flatten(1).sum(1)
    union = (ink + target - ink * target).flatten(1).sum(1)
    return inter / union.clamp_min(1e-6)


def fidelity_loss(ink, tip, target, distance, skel_pts, skel_mask, chamfer_w: float | torch.Tensor) -> torch.Tensor:
    """(B,) loss of soft ink (B, 1, H, W) written along ``tip`` (B, S, >= 2: u, v in image units) for
    ``target`` (B, 1, H, W), with the target's ``distance`` to ink (B, 1, H, W, image units) and its
    skeleton pixel centres ``skel_pts`` (B, P, 2) with their mask (B, P) (``skeleton_points``).
    ``chamfer_w``: the chamfer terms' weight, a number (0: no chamfer terms) or a (B,) tensor on the
    device (the terms computed: a CUDA graph replays it with each iteration's weight, no host test)."""
    loss = 1.0 - soft_iou(ink, target)
    if torch.is_tensor(chamfer_w) or chamfer_w > 0:
        grid = tip[:, None, :, :2] * 2.0 - 1.0  # pixel centres (x + 0.5) / W sit at grid (2u - 1)
        along = F.grid_sample(distance, grid, align_corners=False, padding_mode="border")[:, 0, 0]
        d = torch.cdist(skel_pts, tip[..., :2]).amin(-1)  # (B, P): skeleton pixel -> path
        cover = (d * skel_mask).sum(1) / skel_mask.sum(1).clamp_min(1)
        loss = loss + chamfer_w * (along.mean(1) + cover) * ink.shape[-1] / 4.0  # in units of 4 pixels
    return loss


def skeleton_points(skeletons: torch.Tensor, size: int, points: int | None = None) -> tuple[torch.Tensor, torch.Tensor]:
    """(B, H, W) bool -> padded (B, P, 2) pixel centres in image units and their (B, P) mask, on the
    skeletons' device, each skeleton's pixels in row-major order.

    P is the batch's largest skeleton, or ``points`` where given: a fixed width, as a CUDA graph
    replays one shape for every batch; a skeleton longer than that keeps ``points`` of its pixels evenly
    spaced along their order (the cover term is a mean over them)."""
    b, w = len(skeletons), skeletons.shape[-1]
    flat = skeletons.flatten(1).bool()
    counts = flat.sum(1)
    p = points if points is not None else max(int(counts.max()) if b else 1, 1)
    # every skeleton's pixels first, in row-major order, by a fixed-shape sort (no host test: a CUDA graph replays it)
    n = flat.shape[1]
    where = torch.arange(n, device=flat.device).expand(b, n)
    pixels = torch.where(flat, where, where + n).sort(1).values
    slot = torch.arange(p, device=flat.device)[None, :].expand(b, p)
    long = counts[:, None] > p  # thinned evenly: slot j takes pixel round(j (n - 1) / (p - 1))
    spread = torch.round(slot * (counts[:, None] - 1).clamp_min(0) / max(p - 1, 1)).long()
    rank = torch.where(long, spread, slot)
    mask = slot < counts[:, None]
    at = pixels.gather(1, rank.clamp(max=max(n - 1, 0))) % n if n else rank
    pts = torch.stack([at % w, at // w], -1).float().add(0.5) / size
    return pts * mask[..., None], mask
