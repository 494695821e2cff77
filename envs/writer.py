"""The robot writing module: actor action -> brush path -> arm -> ink -> camera image.

This is the simulated counterpart of the paper's section 3.4, usable without TorchRL (the env wraps it).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import torch

from envs.arm import Arm
from envs.brush import render, render_reference
from envs.camera import Camera
from envs.config import RENDERER_NAMES, WriterConfig  # noqa: F401  (the writer's settings, re-exported)
from envs.path import dense_path

RENDERERS = dict(zip(RENDERER_NAMES, (render, render_reference)))


def check_action(action: torch.Tensor, n_waypoints: int) -> None:
    """Raise a ValueError that names what is wrong with an action batch."""
    want = 3 * n_waypoints
    if action.dim() != 2 or action.shape[-1] != want:
        raise ValueError(
            f"action must have shape (batch, {want}) = {n_waypoints} waypoints x (x, y, z), got {tuple(action.shape)}"
        )
    if not torch.is_floating_point(action):
        raise ValueError(f"action must be a floating-point tensor, got {action.dtype}")
    finite = torch.isfinite(action)
    if not bool(finite.all()):
        b, i = (int(v) for v in (~finite).nonzero()[0])
        raise ValueError(f"action[{b}, {i}] is {float(action[b, i])}: actions must be finite numbers in [0, 1]")
    outside = (action < 0) | (action > 1)
    if bool(outside.any()):
        b, i = (int(v) for v in outside.nonzero()[0])
        raise ValueError(
            f"action[{b}, {i}] = {float(action[b, i]):.6g} (waypoint {i // 3}, {'xyz'[i % 3]}) is outside [0, 1]"
        )


@dataclass
class Written:
    image: torch.Tensor  # (B, 1, H, W) what the camera module hands on
    tip: torch.Tensor  # (B, S, 3) the brush tip's real path (u, v, z)
    flagged: torch.Tensor  # (B,) a target was clamped to the arm's limits
    ink: torch.Tensor  # (B, 1, H, W) the soft ink on the board (differentiable in the actions)


class RobotWriter:
    def __init__(self, config: WriterConfig | None = None, seed: int = 0):
        self.config = config or WriterConfig()
        c = self.config
        self.arm = Arm(c.geometry, c.board, c.servo, c.on_unreachable)
        self.camera = Camera(c.camera, seed=seed) if c.path == "camera" else None

    def tip_path(
        self,
        action: torch.Tensor,
        generator: torch.Generator | None = None,
        check: bool = True,
        n_waypoints: int | None = None,
    ):
        c = self.config
        n = c.n_waypoints if n_waypoints is None else int(n_waypoints)
        if check:
            check_action(action, n)
        waypoints = action.reshape(action.shape[0], n, 3)
        if n == 1:  # a single waypoint is a dab: the brush set down and lifted at one place
            waypoints = waypoints.expand(-1, 2, -1)
        dense = dense_path(waypoints, c.samples_per_segment, c.interpolation)
        return self.arm.tip_path(dense, generator, samples_per_waypoint=c.samples_per_segment, check=check)

    @property
    def capturable(self) -> bool:
        """Can ``write(..., check=False)`` run inside a CUDA graph?  Not through the camera (OpenCV runs on
        the host) or with servo noise (its random stream would be frozen into the graph)."""
        return self.camera is None and self.config.servo.noise_deg == 0

    def write(
        self,
        action: torch.Tensor,
        generator: torch.Generator | None = None,
        check: bool = True,
        n_waypoints: int | None = None,
    ) -> Written:
        """(B, 3 * n_waypoints) actions in [0, 1] -> the written images.  ``n_waypoints``: how many waypoints
        the action holds, when not the config's (the first waypoints of a stroke written in sub-actions).

        Differentiable: with ``action.requires_grad`` the soft ink (``Written.ink``) carries the exact
        gradient through the spline, the inverse kinematics, the Warp forward kinematics and the Warp
        brush (``envs.brush``); the binarised image carries it only with ``straight_through``.

        ``check=False`` skips the host-side checks of the action and of the arm's reach (they read
        values back from the GPU): for a caller that checks ``action`` and ``flagged`` itself, as the
        CUDA-graph training step does, and replays through ``write(action)`` to get the error."""
        c = self.config
        tip, flagged = self.tip_path(action, generator, check, n_waypoints)
        render = RENDERERS[c.renderer]
        if self.camera is None:
            if c.binarize:  # the binary image from the renderer's own pass (1 where ink >= 0.5)
                ink, image = render(tip, c.brush, c.resolution, binarised=True)
                if c.straight_through:
                    image = image + (ink - ink.detach())
            else:
                ink = render(tip, c.brush, c.resolution)
                image = ink
        else:
            board_tip = torch.cat([self.camera.board_uv(tip[..., :2]), tip[..., 2:]], dim=-1)
            scale = c.camera.board_resolution / self.camera.board_px  # the brush is drawn on a bigger board
            brush = replace(c.brush, r_min=c.brush.r_min * scale, r_max=c.brush.r_max * scale)
            ink = render(board_tip, brush, self.camera.board_px)
            image = self.camera.capture(ink, c.resolution)  # OpenCV on the host: no gradient
        return Written(image=image[:, None], tip=tip, flagged=flagged, ink=ink[:, None])
