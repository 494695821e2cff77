"""The fidelity learners' varied states (``algorithm.pathwise.augment``, ``self_written_fraction``):
random variations of data set strokes and strokes the robot itself wrote, with the fidelity reward's
targets of each (distance transform, skeleton).

The random draws are made on the host from the run's generator, in the order the eager iteration drew
them (``VariedStates.draw``); everything made from them is made on the states' device with no host test
(``VariedStates.make``): augmented, written at twice the resolution, cropped (``envs.batch_crop``),
thinned and measured there, so a GPU's iteration, states included, is one CUDA graph.
"""

from __future__ import annotations

from dataclasses import replace

import torch
import torch.nn.functional as F

from calligraphy.fit.objective import skeleton_points
from calligraphy.fit.skeleton import distance_to_ink, thin_checked
from envs import RobotWriter
from envs.batch_crop import crop_to_square

__all__ = ["SKELETON_HEADROOM", "VariedStates", "augment_strokes", "random_strokes", "stroke_targets"]

SKELETON_HEADROOM = 2  # a varied stroke's skeleton may be this many times the data's longest (scale <= 1.1,
# rotation, a self-written stroke) before its points are thinned to the fixed width a CUDA graph replays

TARGETS = ("target_distance", "skeleton_points", "skeleton_mask")


def stroke_targets(images: torch.Tensor, points: int | None = None) -> dict[str, torch.Tensor]:
    """What the fidelity reward needs of target images (N, 1, H, W), on their device: their distance
    transforms and skeletons (``points`` columns wide where given, else the longest's: ``skeleton_points``),
    and whether each skeleton settled (``thin_checked``)."""
    skeletons, settled = thin_checked(images[:, 0])
    pts, mask = skeleton_points(skeletons, images.shape[-1], points)
    return {
        "target_distance": distance_to_ink(images),
        "skeleton_points": pts,
        "skeleton_mask": mask,
        "skeleton_settled": settled,
    }


def augment_strokes(images: torch.Tensor, u: torch.Tensor, max_degrees: float = 15.0, min_ink: int = 6) -> torch.Tensor:
    """Random variations of binary strokes (N, 1, H, W) from ``u`` (N, 5) uniform draws: a rotation
    (+-``max_degrees``), scale (0.85-1.1) and shift (+-2 px), then one of thinner (a 3x3 erosion), thicker
    (a 3x3 dilation) or as is.  The data set's strokes are one hand's Kai outlines; a policy trained on
    variations of them writes strokes of other widths and slants too.  A variation that leaves under
    ``min_ink`` pixels is replaced by the stroke itself."""
    w = images.shape[-1]
    angle = (2 * u[:, 0] - 1) * max_degrees * torch.pi / 180
    scale = 0.85 + 0.25 * u[:, 1]
    shift = (2 * u[:, 2:4] - 1) * (4.0 / w)  # 2 px in grid units (the grid spans 2)
    cos, sin = torch.cos(angle) / scale, torch.sin(angle) / scale
    theta = torch.stack([torch.stack([cos, -sin, shift[:, 0]], 1), torch.stack([sin, cos, shift[:, 1]], 1)], 1)
    grid = F.affine_grid(theta, list(images.shape), align_corners=False)
    out = (F.grid_sample(images, grid, align_corners=False) >= 0.5).float()
    dilated = F.max_pool2d(out, 3, 1, 1)
    eroded = -F.max_pool2d(-out, 3, 1, 1)
    whole = eroded.flatten(1).sum(1) >= 0.5 * out.flatten(1).sum(1)
    eroded = torch.where(whole[:, None, None, None], eroded, out)
    pick = u[:, 4:5, None, None]
    out = torch.where(pick < 1 / 3, eroded, torch.where(pick < 2 / 3, dilated, out))
    keep = out.flatten(1).sum(1) >= min_ink
    return torch.where(keep[:, None, None, None], out, images)


def random_strokes(n: int, n_waypoints: int, gen: torch.Generator) -> torch.Tensor:
    """(n, 3 * n_waypoints) actions of smooth random strokes: a start in the writing area, a heading
    that turns a little at each waypoint, steps of one length per stroke, a press per stroke with a
    little variation along it."""
    u = torch.rand(n, 4, generator=gen)
    start = 0.2 + 0.6 * u[:, :2]
    heading = 2 * torch.pi * u[:, 2]
    step = 0.06 + 0.1 * u[:, 3]
    turns = 0.5 * torch.randn(n, n_waypoints - 1, generator=gen)
    angles = heading[:, None] + torch.cumsum(turns, dim=1)
    steps = step[:, None, None] * torch.stack([torch.cos(angles), torch.sin(angles)], dim=-1)
    uv = torch.cat([start[:, None], start[:, None] + torch.cumsum(steps, dim=1)], dim=1)
    press = 0.3 * torch.rand(n, 1, generator=gen) + 0.05 * torch.randn(n, n_waypoints, generator=gen)
    return torch.cat([uv, press[..., None]], dim=-1).clamp(0.02, 0.98).reshape(n, -1)


class VariedStates:
    """A batch's varied states: the first ``self_written`` rows strokes the robot wrote from
    ``random_strokes`` (their label that of the data stroke they replace, a random class), the rest the
    drawn data strokes, augmented where ``augment``; their targets ``skeleton_width`` points wide (one
    width for every batch: a captured update replays one shape)."""

    def __init__(self, writer: RobotWriter, augment: bool, self_written: int, margin: float, skeleton_width: int):
        self.augment, self.self_written, self.margin = augment, self_written, margin
        self.skeleton_width, self.resolution = skeleton_width, writer.config.resolution
        self.n_waypoints = writer.config.n_waypoints
        # written at twice the resolution, so the crop does not blow up coarse pixels
        self.fine = RobotWriter(replace(writer.config, resolution=2 * self.resolution)) if self_written else None

    def draw(self, n: int, gen: torch.Generator) -> dict[str, torch.Tensor]:
        """The host's random draws for ``n`` states, in the eager order (the variations, then the strokes)."""
        d = {"augment": torch.rand(n, 5, generator=gen)} if self.augment else {}
        if self.self_written:
            d["strokes"] = random_strokes(self.self_written, self.n_waypoints, gen)
        return d

    def self_written_states(self, actions: torch.Tensor) -> torch.Tensor:
        """(k, 1, H, W) strokes the robot wrote from ``actions``, cropped as the data set is (``crop``)."""
        with torch.no_grad():
            ink = self.fine.write(actions, check=False).image
        return crop_to_square(ink, self.margin, self.resolution)

    def make(self, images: torch.Tensor, draws) -> dict[str, torch.Tensor]:
        """The states (``observation``) made from the drawn data strokes ``images`` and ``draws``, with their
        targets, on the images' device."""
        if self.augment:
            images = augment_strokes(images, draws["augment"])
        if self.self_written:
            images = torch.cat([self.self_written_states(draws["strokes"]), images[self.self_written :]])
        return {"observation": images, **stroke_targets(images, self.skeleton_width)}
