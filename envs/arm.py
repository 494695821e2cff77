"""The 4-DOF writing arm: closed-form inverse kinematics, Warp forward kinematics, limits and servos.

The paper's robot (section 3.4, Fig. 6) turns each Cartesian brush position into joint angles by
inverse kinematics, with the wrist j4 fixed while writing so that only j1..j3 move.  The defaults
describe a desktop arm of the Dobot Magician kind (a parallelogram keeps the brush vertical).  The
simulation runs the joints, not the targets, through forward kinematics: servo noise and backlash
move the brush exactly as they would move a real one.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import torch

from envs import warp_bridge
from envs.config import ArmGeometry, BoardFrame, ServoModel, limits_tensor  # noqa: F401  (the arm's settings, re-exported)
from envs.kernels.arm_path import arm_path_kernel
from envs.kernels.fk import fk_kernel


class UnreachableWaypointError(ValueError):
    """A brush target outside the arm's reach or joint limits (``on_unreachable='error'``)."""


def inverse_kinematics(xyz: torch.Tensor, geo: ArmGeometry) -> tuple[torch.Tensor, torch.Tensor]:
    """Closed-form IK, elbow up.  (..., 3) tip positions -> (..., 3) joints j1..j3 (radians), reachable mask.

    Unreachable points get the nearest reachable configuration (the arm stretched toward them).
    """
    x, y, z = xyz.unbind(-1)
    j1 = torch.atan2(y, x)
    r = torch.sqrt(x * x + y * y) - geo.tool_offset
    h = z + geo.brush_length - geo.shoulder_height
    l2, l3 = geo.upper_arm, geo.forearm
    dist2 = r * r + h * h
    c3 = (dist2 - l2 * l2 - l3 * l3) / (2 * l2 * l3)
    in_reach = (c3 >= -1.0) & (c3 <= 1.0) & (r > 0)
    j3 = -torch.acos(c3.clamp(-1.0, 1.0))
    j2 = torch.atan2(h, r) - torch.atan2(l3 * torch.sin(j3), l2 + l3 * torch.cos(j3))
    joints = torch.stack([j1, j2, j3], dim=-1)
    lim = geo.limits(xyz.device).to(xyz.dtype)
    within = ((joints >= lim[:, 0]) & (joints <= lim[:, 1])).all(dim=-1)
    return joints, in_reach & within


def clamp_joints(joints: torch.Tensor, geo: ArmGeometry) -> torch.Tensor:
    lim = geo.limits(joints.device).to(joints.dtype)
    return torch.maximum(torch.minimum(joints, lim[:, 1]), lim[:, 0])


def apply_servos(joints: torch.Tensor, servo: ServoModel, generator: torch.Generator | None) -> torch.Tensor:
    """(B, S, 3) commanded joints -> joints as the servos deliver them."""
    out = joints
    if servo.noise_deg > 0:
        noise = torch.randn(joints.shape, generator=generator, device=joints.device, dtype=joints.dtype)
        out = out + noise * math.radians(servo.noise_deg)
    if servo.backlash_deg > 0:
        half = 0.5 * math.radians(servo.backlash_deg)
        pos = out[:, 0]
        steps = [pos]
        for s in range(1, out.shape[1]):
            cmd = out[:, s]
            gap = cmd - pos
            pos = torch.where(gap.abs() > half, cmd - half * gap.sign(), pos)
            steps.append(pos)
        out = torch.stack(steps, dim=1)
    return out


def forward_kinematics_warp(joints: torch.Tensor, geo: ArmGeometry) -> torch.Tensor:
    """(B, S, 3) joints -> (B, S, 3) tip positions through the Warp kernel (differentiable).

    float64 joints run the float64 kernel (gradient checks); any other dtype runs in float32."""
    if joints.dim() != 3 or joints.shape[-1] != 3:
        raise ValueError(f"joints must be (batch, samples, 3), got {tuple(joints.shape)}")
    return _ForwardKinematics.apply(warp_bridge.kernel_dtype(joints), geo)


def _fk_launch(joints: torch.Tensor, geo: ArmGeometry, tips: torch.Tensor, adj: tuple | None = None) -> None:
    kernel = fk_kernel(warp_bridge.scalar_type(joints.dtype))
    vec3 = warp_bridge.warp_module().types.vector(length=3, dtype=warp_bridge.scalar_type(joints.dtype))
    lengths = [float(v) for v in (geo.shoulder_height, geo.upper_arm, geo.forearm, geo.tool_offset, geo.brush_length)]
    wrap = warp_bridge.as_warp
    adj_inputs = None if adj is None else [wrap(adj[0], vec3), *[0.0] * len(lengths), wrap(adj[1], vec3)]
    warp_bridge.launch(
        kernel,
        dim=joints.shape[:2],
        inputs=[wrap(joints, vec3), *lengths, wrap(tips, vec3)],
        device=joints.device,
        adj_inputs=adj_inputs,
    )


def _arm_path_constants(geo: ArmGeometry, board: BoardFrame, device: torch.device, dtype: torch.dtype) -> tuple:
    lengths = (geo.shoulder_height, geo.upper_arm, geo.forearm, geo.tool_offset, geo.brush_length)
    frame = (board.centre[0], board.centre[1], board.side, board.press_max)
    return _constants(
        tuple(map(float, lengths)),
        tuple(map(float, frame)),
        (*geo.j1_limits, *geo.j2_limits, *geo.j3_limits),
        device,
        dtype,
    )


@functools.lru_cache(maxsize=32)
def _constants(lengths: tuple, frame: tuple, limits_deg: tuple, device: torch.device, dtype: torch.dtype) -> tuple:
    # made once per arm, device and dtype: a host-to-device copy on every write would break CUDA-graph capture
    limits = limits_tensor(
        *(tuple(limits_deg[i : i + 2]) for i in (0, 2, 4)), device
    )  # the radians clamp_joints compares with
    return (
        torch.tensor(lengths, dtype=dtype, device=device),
        torch.tensor(frame, dtype=dtype, device=device),
        limits.to(dtype).flatten(),
    )


def _arm_path_launch(uvz, geo, board, tips, bad, adj=None) -> None:
    kernel = arm_path_kernel(warp_bridge.scalar_type(uvz.dtype))
    wp = warp_bridge.warp_module()
    vec3 = wp.types.vector(length=3, dtype=warp_bridge.scalar_type(uvz.dtype))
    wrap = warp_bridge.as_warp
    consts = [wrap(c) for c in _arm_path_constants(geo, board, uvz.device, uvz.dtype)]
    inputs = [wrap(uvz, vec3), *consts, wrap(tips, vec3), wrap(bad)]
    adj_inputs = None if adj is None else [wrap(adj[0], vec3), None, None, None, wrap(adj[1], vec3), None]
    warp_bridge.launch(kernel, dim=uvz.shape[:2], inputs=inputs, device=uvz.device, adj_inputs=adj_inputs)


class _ArmPath(torch.autograd.Function):
    """Board targets (B, S, 3) -> (tips (B, S, 3), bad (B, S) int32) through the fused kernel."""

    @staticmethod
    def forward(ctx, uvz, geo: ArmGeometry, board: BoardFrame):
        tips = torch.empty_like(uvz)
        bad = torch.empty(uvz.shape[:2], dtype=torch.int32, device=uvz.device)
        _arm_path_launch(uvz, geo, board, tips, bad)
        ctx.save_for_backward(uvz)
        ctx.geo, ctx.board = geo, board
        ctx.mark_non_differentiable(bad)
        return tips, bad

    @staticmethod
    def backward(ctx, grad_tips, _grad_bad):
        (uvz,) = ctx.saved_tensors
        grad = torch.zeros_like(uvz)
        scratch = (torch.empty_like(uvz), torch.empty(uvz.shape[:2], dtype=torch.int32, device=uvz.device))
        _arm_path_launch(uvz, ctx.geo, ctx.board, *scratch, adj=(grad, grad_tips.to(uvz.dtype).contiguous()))
        return grad, None, None


def arm_path_warp(uvz: torch.Tensor, geo: ArmGeometry, board: BoardFrame) -> tuple[torch.Tensor, torch.Tensor]:
    """(B, S, 3) board targets -> the tip's path (B, S, 3) and the per-sample "out of reach" mask (B, S) of
    an ideal arm (no servo noise or backlash), in one Warp kernel (``envs.kernels.arm_path``); the same as
    ``inverse_kinematics`` -> ``clamp_joints`` -> ``forward_kinematics_warp`` (differentiable)."""
    tips, bad = _ArmPath.apply(warp_bridge.kernel_dtype(uvz), geo, board)
    return tips, bad.bool()


class _ForwardKinematics(torch.autograd.Function):
    @staticmethod
    def forward(ctx, joints, geo: ArmGeometry):
        tips = torch.empty_like(joints)
        _fk_launch(joints, geo, tips)
        ctx.save_for_backward(joints)
        ctx.geo = geo
        return tips

    @staticmethod
    def backward(ctx, grad_tips):
        (joints,) = ctx.saved_tensors
        grad_joints = torch.zeros_like(joints)
        _fk_launch(
            joints, ctx.geo, torch.empty_like(joints), adj=(grad_joints, grad_tips.to(joints.dtype).contiguous())
        )
        return grad_joints, None


@dataclass
class Arm:
    """Drives the brush along a dense path of Cartesian targets and reports where it really went."""

    geometry: ArmGeometry = field(default_factory=ArmGeometry)
    board: BoardFrame = field(default_factory=BoardFrame)
    servo: ServoModel = field(default_factory=ServoModel)
    on_unreachable: str = "error"  # or "clamp": clamp to the limits and flag the stroke
    # on a GPU, the ideal arm's path as one Warp kernel; False: the op-by-op path everywhere
    # (python -m calligraphy.bench brush times both)
    fuse_on_gpu: bool = True

    def __post_init__(self):
        if self.on_unreachable not in ("error", "clamp"):
            raise ValueError(f"on_unreachable must be 'error' or 'clamp', got {self.on_unreachable!r}")

    def joints_for(self, uvz: torch.Tensor, samples_per_waypoint: int = 1, check: bool = True):
        """(B, S, 3) board targets -> joints (B, S, 3) and a per-stroke 'was clamped' flag (B,).

        ``samples_per_waypoint`` maps a dense sample back to the waypoint interval it belongs to, so
        an error names the waypoint a user gave rather than an internal sample.  ``check=False``
        never reads the flag back to the host (no synchronisation, so it can run inside a CUDA graph):
        it always clamps, which leaves reachable joints unchanged, and the caller reads the flag.
        """
        joints, ok = inverse_kinematics(self.board.to_base(uvz), self.geometry)
        bad = ~ok
        if not check:
            return clamp_joints(joints, self.geometry), bad.any(dim=-1)
        if bool(bad.any()):
            if self.on_unreachable == "error":
                b, s = (int(i) for i in bad.nonzero()[0])
                w = s // samples_per_waypoint
                where = "at waypoint" if s % samples_per_waypoint == 0 else "on the path after waypoint"
                raise UnreachableWaypointError(
                    f"stroke {b}: brush target {where} {w} (u, v, z) = "
                    f"{tuple(round(float(c), 4) for c in uvz[b, s])} is outside the arm's reach or joint limits; "
                    "set robot.on_unreachable=clamp to clamp and flag instead"
                )
            joints = clamp_joints(joints, self.geometry)
        return joints, bad.any(dim=-1)

    def fused(self, uvz: torch.Tensor) -> bool:
        """Does ``tip_path`` take the one-kernel path (``arm_path_warp``)?  On a GPU, for an ideal arm: there
        it replaces some forty small kernels.  The CPU keeps the op-by-op path (and its numbers)."""
        return self.fuse_on_gpu and uvz.is_cuda and self.servo.noise_deg == 0 and self.servo.backlash_deg == 0

    def tip_path(
        self,
        uvz: torch.Tensor,
        generator: torch.Generator | None = None,
        samples_per_waypoint: int = 1,
        check: bool = True,
    ):
        """(B, S, 3) board targets -> (B, S, 3) the brush tip's real path (u, v, z) and the clamp flag."""
        if self.fused(uvz):
            tips, bad = arm_path_warp(uvz, self.geometry, self.board)
            if check and self.on_unreachable == "error" and bool(bad.any()):
                self.joints_for(uvz, samples_per_waypoint, check)  # raises the error that names the waypoint
            return tips, bad.any(dim=-1)
        joints, flagged = self.joints_for(uvz, samples_per_waypoint, check)
        joints = apply_servos(joints, self.servo, generator)
        tips = forward_kinematics_warp(joints, self.geometry)
        return self.board.from_base(tips), flagged
