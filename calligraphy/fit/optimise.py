"""Waypoints for stroke images by gradient descent through the differentiable writer.

For every image, several starts (the skeleton's path in both directions, at two press depths) are
optimised together in one batch: Adam on the logits of the 18 action numbers (so an action stays in
(0, 1), the arm's writing volume), the exact gradient of the soft ink through spline, IK, the Warp
forward kinematics and the Warp brush (``envs``).  The loss is

    (1 - soft IoU(ink, target)) + w(t) * (mean distance of the tip path to the ink
                                          + mean distance of the target's skeleton to the tip path)

The soft IoU has a gradient only where the ink's soft edge meets the target; the two chamfer terms
(distance transform of the target sampled along the tip path, and skeleton-to-path distances) pull a
stroke that is far off towards the ink and along its whole length.  Their weight w decays to 0, and
the brush's soft edge is widened at first and narrowed to the robot's own width, so the last steps
optimise the real soft ink.  The binarised ink (the paper's output) does not depend on the edge
width, so every step's hard IoU is exact: the best iterate of every start is kept, and the best
start wins.  An optional cross-entropy-method pass (``cem_iterations``) refines around it.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import torch

from calligraphy.config.fit import FitConfig  # noqa: F401  (re-exported)
from calligraphy.fit.objective import fidelity_loss, skeleton_points
from calligraphy.fit.skeleton import distance_to_ink, initial_waypoints
from envs import RobotWriter, WriterConfig
from envs.brush import render

__all__ = ["FitConfig", "FitResult", "fit_strokes", "hard_iou"]


@dataclass
class FitResult:
    actions: torch.Tensor  # (N, 3 * n_waypoints) in [0, 1]
    iou: torch.Tensor  # (N,) hard IoU of the written stroke with its target
    start_iou: torch.Tensor  # (N,) the best start's IoU before optimisation


def hard_iou(written: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """(B, ...) binary images -> (B,) IoU (1 for two empty images)."""
    t = target.flatten(1) > 0.5
    return mask_iou(written.flatten(1) > 0.5, t, t.count_nonzero(1))


def mask_iou(w: torch.Tensor, t: torch.Tensor, t_px: torch.Tensor) -> torch.Tensor:
    """(B, P) bool masks and the second's (B,) pixel counts -> (B,) IoU (1 for two empty masks)."""
    # |w| + |t| - |w & t|, counted by count_nonzero: torch's sum of a bool tensor widens it to int64 first (15x slower)
    inter = (w & t).count_nonzero(1)
    union = (w.count_nonzero(1) + t_px - inter).float()
    return torch.where(union > 0, inter.float() / union.clamp_min(1), torch.ones_like(union))


def _starts(images: torch.Tensor, writer: WriterConfig, scales) -> tuple[torch.Tensor, torch.Tensor]:
    """(N, 1, H, W) -> (N, K, n, 3) starting waypoints and the (N, H, W) skeletons."""
    wps, skeletons = initial_waypoints(images, writer.n_waypoints, writer.brush.r_min, writer.brush.r_max)
    starts = []
    for scale in scales:
        scaled = torch.cat([wps[..., :2], wps[..., 2:] * scale], dim=-1)
        starts += [scaled, scaled.flip(1)]
    return torch.stack(starts, dim=1), skeletons


class _Objective:
    """The fitting loss for one batch of (start, target) pairs."""

    def __init__(self, writer: WriterConfig, targets, dist, skel_pts, skel_mask):
        self.writer, self.robot = writer, RobotWriter(replace(writer, on_unreachable="clamp"))
        self.targets, self.dist, self.skel_pts, self.skel_mask = targets, dist, skel_pts, skel_mask
        self.target_ink = targets.flatten(1) > 0.5  # the hard IoU of every step against these, computed once
        self.target_px = self.target_ink.count_nonzero(1)

    def hard_iou(self, hard: torch.Tensor) -> torch.Tensor:
        """(B, 1, H, W) bool written ink -> (B,) IoU with the targets, their masks counted once."""
        return mask_iou(hard.flatten(1), self.target_ink, self.target_px)

    def __call__(self, actions: torch.Tensor, edge_px: float, chamfer_w: float):
        c = self.writer
        tip, _ = self.robot.tip_path(actions, check=False)
        ink = render(tip, replace(c.brush, edge_px=edge_px), c.resolution)[:, None]
        loss = fidelity_loss(ink, tip, self.targets, self.dist, self.skel_pts, self.skel_mask, chamfer_w)
        return loss, ink.detach() >= 0.5


def _logit(a: torch.Tensor, eps: float = 1e-3) -> torch.Tensor:
    a = a.clamp(eps, 1 - eps)
    return torch.log(a) - torch.log1p(-a)


def _descend(objective: _Objective, start: torch.Tensor, cfg: FitConfig) -> tuple[torch.Tensor, torch.Tensor]:
    """Adam from ``start`` (B, 3n); returns the best iterate per row and its hard IoU."""
    theta = _logit(start).requires_grad_(True)
    opt = torch.optim.Adam([theta], lr=cfg.lr)
    best = start.clone()
    with torch.no_grad():
        _, hard = objective(start, objective.writer.brush.edge_px, 0.0)
        best_iou = objective.hard_iou(hard)
    final_edge = objective.writer.brush.edge_px
    for step in range(cfg.steps):
        frac = step / max(cfg.steps - 1, 1)
        edge = cfg.edge_px_start + (final_edge - cfg.edge_px_start) * min(frac / max(cfg.chamfer_until, 1e-9), 1.0)
        w = cfg.chamfer_weight * max(0.0, 1.0 - frac / cfg.chamfer_until) if cfg.chamfer_until > 0 else 0.0
        actions = torch.sigmoid(theta)
        loss, hard = objective(actions, edge, w)
        with torch.no_grad():  # the hard ink of these actions: keep each row's best
            score = objective.hard_iou(hard)
            better = score > best_iou
            best[better], best_iou[better] = actions.detach()[better], score[better]
        opt.zero_grad(set_to_none=True)
        loss.sum().backward()
        opt.step()
    with torch.no_grad():
        actions = torch.sigmoid(theta)
        _, hard = objective(actions, final_edge, 0.0)
        score = objective.hard_iou(hard)
        better = score > best_iou
        best[better], best_iou[better] = actions[better], score[better]
    return best, best_iou


@torch.no_grad()
def _cem(writer: WriterConfig, targets: torch.Tensor, mean: torch.Tensor, best_iou: torch.Tensor, cfg: FitConfig, gen):
    """Cross-entropy method around ``mean`` (N, 3n): Gaussian samples, the elites' mean and std."""
    robot = RobotWriter(replace(writer, on_unreachable="clamp"))
    n, d = mean.shape
    best = mean.clone()
    sigma = torch.full_like(mean, cfg.cem_sigma)
    for _ in range(cfg.cem_iterations):
        noise = torch.randn(n, cfg.cem_samples, d, generator=gen, device=mean.device)
        samples = (mean[:, None] + sigma[:, None] * noise).clamp(0.0, 1.0)
        samples[:, 0] = mean  # the mean itself competes
        written = robot.write(samples.reshape(-1, d), check=False).image
        score = hard_iou(written, targets.repeat_interleave(cfg.cem_samples, 0)).reshape(n, cfg.cem_samples)
        top, idx = score.topk(cfg.cem_elites, dim=1)
        elites = samples.gather(1, idx[..., None].expand(-1, -1, d))
        better = top[:, 0] > best_iou
        best[better], best_iou[better] = elites[better, 0], top[better, 0]
        mean, sigma = elites.mean(1), elites.std(1).clamp_min(1e-3)
    return best, best_iou


def _check_images(images: torch.Tensor, res: int) -> None:
    """A ValueError for a batch the writer cannot fit: not (N, 1, res, res), or an image all paper or all ink."""
    if images.dim() != 4 or images.shape[1] != 1 or images.shape[2:] != (res, res):
        raise ValueError(f"images must be (N, 1, {res}, {res}) for this writer, got {tuple(images.shape)}")
    ink_px = (images > 0.5).flatten(1).sum(1)
    for i in torch.nonzero((ink_px == 0) | (ink_px == res * res)).flatten().tolist()[:1]:
        raise ValueError(f"image {i} has {'no ink' if ink_px[i] == 0 else 'no paper'}: nothing to fit")


def _given_or_skeleton_starts(images, writer: WriterConfig, cfg: FitConfig, given: torch.Tensor | None):
    """(N, K, n, 3) starts: the skeleton's (K of them), or the ``given`` (N, n, 3) as one; and the skeletons."""
    starts, skeletons = _starts(images, writer, cfg.press_scales)
    if given is None:
        return starts, skeletons
    if given.shape != (len(images), writer.n_waypoints, 3):
        raise ValueError(
            f"starts must be (N, {writer.n_waypoints}, 3) for {len(images)} images, got {tuple(given.shape)}"
        )
    return given.float()[:, None], skeletons


def fit_strokes(
    images: torch.Tensor,
    writer: WriterConfig | None = None,
    config: FitConfig | None = None,
    device: str | torch.device = "cpu",
    starts: torch.Tensor | None = None,
) -> FitResult:
    """(N, 1, H, W) binary stroke images (1 = ink) -> the waypoints that write them best.

    ``starts`` (N, n, 3) replaces the skeleton's starts with one start per image (a policy's
    waypoints, to refine): the result is never worse than it, since the start's own IoU competes.
    Raises ValueError for a batch the writer cannot fit (wrong shape or resolution, an image with
    no ink or no paper)."""
    writer = writer or WriterConfig()
    cfg = config or FitConfig()
    if writer.path != "fast":
        raise ValueError("fit needs the writer's fast path (robot.path=fast): the camera path has no gradient")
    _check_images(images, writer.resolution)
    res = writer.resolution
    device = torch.device(device)
    images = (images > 0.5).float()
    starts, skeletons = _given_or_skeleton_starts(images, writer, cfg, starts)
    n, k = starts.shape[:2]
    gen = torch.Generator(device=device).manual_seed(cfg.seed)
    actions = torch.empty(n, 3 * writer.n_waypoints)
    ious = torch.empty(n)
    start_ious = torch.empty(n)
    per_chunk = max(1, cfg.batch // k)
    for lo in range(0, n, per_chunk):
        hi = min(n, lo + per_chunk)
        m = hi - lo
        targets = images[lo:hi].to(device).repeat_interleave(k, 0)
        pts, mask = skeleton_points(skeletons[lo:hi], res)
        objective = _Objective(
            writer,
            targets,
            distance_to_ink(images[lo:hi]).to(device).repeat_interleave(k, 0),
            pts.to(device).repeat_interleave(k, 0),
            mask.to(device).repeat_interleave(k, 0),
        )
        start = starts[lo:hi].reshape(m * k, -1).to(device)
        with torch.no_grad():
            _, hard0 = objective(start, writer.brush.edge_px, 0.0)
            start_iou = hard_iou(hard0, targets).reshape(m, k).amax(1)
        best, best_iou = _descend(objective, start, cfg)
        best_iou, pick = best_iou.reshape(m, k).max(1)
        best = best.reshape(m, k, -1)[torch.arange(m, device=device), pick]
        if cfg.cem_iterations:
            best, best_iou = _cem(writer, images[lo:hi].to(device), best, best_iou, cfg, gen)
        actions[lo:hi], ious[lo:hi], start_ious[lo:hi] = best.cpu(), best_iou.cpu(), start_iou.cpu()
    return FitResult(actions=actions, iou=ious, start_iou=start_ious)
