"""The arm's trajectory: waypoints -> joint angles at the control rate, with the pen state.

A stroke's brush path is the writer's own (the same spline through the waypoints, sampled finely),
re-timed by arc length with a time law (``TimeLaw``); a character is its strokes in order, joined by
moves in the air (``Travel``): lift straight up to a safe height, move across at the travel speed,
lower straight down above the next stroke's start.  Every sample goes through ``Arm.joints_for``
(reach and joint limits, the robot's ``on_unreachable`` policy), every sample is checked against
the joint limits once more and every step between samples against the arm's maximum joint speed, so
what a caller sends to the arm is what was checked.  Moves in the air are slowed down until they
respect the joint speed; a stroke that cannot be written at its own speed is an error (its speed
is the user's setting).

Pen state per sample: 1 while the brush touches the paper (the stroke, and the short vertical moves
that press it to the first waypoint's depth and lift it back to the surface), 0 in the air (every
such sample strictly above the surface).  Nothing here knows about learning.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
import torch

from envs.arm import Arm, UnreachableWaypointError, forward_kinematics_warp
from envs.path import dense_path
from envs.writer import WriterConfig

__all__ = [
    "PEN_DOWN",
    "PEN_UP",
    "PROFILES",
    "JointSpeedError",
    "TimeLaw",
    "Trajectory",
    "Travel",
    "character_trajectory",
    "check_joint_limits",
    "check_joint_speed",
    "stroke_trajectory",
]

PROFILES = ("minimum_jerk", "constant")
PEN_DOWN, PEN_UP = 1, 0
FINE_SAMPLES = 64  # spline samples per waypoint segment for the arc length (chord error << 0.1 mm)
LIMIT_TOL = 1e-9  # radians: clamped joints sit exactly on a limit, allow float rounding only
SPEED_MARGIN = 0.95  # a slowed air move aims this far under the joint-speed limit (sampling rounds)
MAX_SAMPLES = 1_000_000  # samples of one move: 10,000 s at 100 Hz; more is a typo in a speed or the rate


class JointSpeedError(ValueError):
    """A step between two samples would turn a joint faster than the arm's maximum joint speed."""


class TrajectoryTooLongError(ValueError):
    """A time law that would sample a move more than ``MAX_SAMPLES`` times (refused before allocating)."""


@dataclass
class TimeLaw:
    """How a stroke is timed: ``duration_s``, or, when that is None, path length / ``speed_m_s``."""

    control_rate_hz: float = 100.0
    speed_m_s: float = 0.04  # mean brush speed along the path (3-D: pressing counts as motion)
    duration_s: float | None = None
    profile: str = "minimum_jerk"  # starts and stops at rest (peak speed 1.875 x the mean), or constant
    max_samples: int = MAX_SAMPLES  # of the whole trajectory: every move's samples counted before it is sampled

    def __post_init__(self):
        if self.profile not in PROFILES:
            raise ValueError(f"unknown profile {self.profile!r}; expected one of {PROFILES}")

    @property
    def period(self) -> float:
        return 1.0 / self.control_rate_hz


@dataclass
class Travel:
    """The moves between strokes, in the air."""

    lift_m: float = 0.02  # safe height of the brush tip above the paper while travelling
    speed_m_s: float = 0.1  # mean speed of each air move (slowed further if a joint would be too fast)
    profile: str = "minimum_jerk"

    def __post_init__(self):
        if not self.lift_m > 0:
            raise ValueError(f"travel lift_m must be > 0 (the brush must leave the paper), got {self.lift_m}")
        if not self.speed_m_s > 0:
            raise ValueError(f"travel speed_m_s must be > 0, got {self.speed_m_s}")
        if self.profile not in PROFILES:
            raise ValueError(f"unknown travel profile {self.profile!r}; expected one of {PROFILES}")


@dataclass
class Trajectory:
    t: np.ndarray  # (S,) seconds
    joints: np.ndarray  # (S, 4) commanded radians j1..j4
    tip: np.ndarray  # (S, 3) metres, base frame: where forward kinematics puts the brush tip
    path_length_m: float  # along the strokes (on the paper)
    duration_s: float
    clamped_samples: int  # samples clamped to a joint limit (robot.on_unreachable=clamp)
    pen: np.ndarray  # (S,) PEN_DOWN on the paper, PEN_UP in the air
    stroke: np.ndarray  # (S,) the stroke a sample writes or travels to, in order
    segments: list = field(default_factory=list)  # per move: kind, stroke, pen, start_s, end_s, length_m

    @property
    def joint_speeds(self) -> np.ndarray:
        """(S - 1, 4) rad/s between consecutive samples."""
        return np.abs(np.diff(self.joints, axis=0)) / np.diff(self.t)[:, None] if len(self.t) > 1 else np.zeros((0, 4))


def _progress(tau: np.ndarray, profile: str) -> np.ndarray:
    """Fraction of the path done at fraction ``tau`` of the time."""
    if profile == "constant":
        return tau
    # minimum jerk: the brush starts and stops with zero speed and acceleration, as a servo can follow
    return tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)


def _arc(fine: np.ndarray) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(fine, axis=0), axis=1))])


def _timed(
    fine: np.ndarray, duration: float, rate: float, profile: str, budget: int = MAX_SAMPLES
) -> tuple[np.ndarray, np.ndarray]:
    """(F, 3) path -> sample times k / rate from 0 and the points there; the last sample is the
    first at or after ``duration``, holding the path's end.  ``budget``: the samples the trajectory has left."""
    cum = _arc(fine)
    length = float(cum[-1])
    samples = duration * rate
    if not samples + 1 <= budget:  # refused before anything of that size is allocated (NaN too)
        raise TrajectoryTooLongError(
            f"a move of {duration:.3g} s at {rate:g} Hz would take {samples + 1:.3g} samples, more than the {budget:,} "
            f"left of the trajectory's max_samples: raise speed_m_s (the path is {length:.4f} m), or set duration_s, "
            "or lower control_rate_hz"
        )
    n = int(math.ceil(samples - 1e-9))
    t = np.arange(n + 1) / rate
    s = _progress(np.clip(t / duration, 0.0, 1.0), profile) * length
    xyz = (
        np.stack([np.interp(s, cum, fine[:, k]) for k in range(3)], axis=1)
        if length > 0
        else np.repeat(fine[:1], len(t), 0)
    )
    return t, xyz


def _joints(xyz: np.ndarray, t: np.ndarray, writer_cfg: WriterConfig, what: str) -> tuple[np.ndarray, int]:
    """(S, 3) base-frame targets -> (S, 3) joints through ``Arm.joints_for``, each sample its own
    batch item so the clamp flag is per sample; an error names the time and the move."""
    c = writer_cfg
    arm = Arm(c.geometry, c.board, on_unreachable=c.on_unreachable)
    uvz = c.board.from_base(torch.from_numpy(xyz))[:, None]
    joints, flagged = arm.joints_for(uvz, check=False)  # always clamps; the policy is applied here
    if bool(flagged.any()) and c.on_unreachable == "error":
        s = int(flagged.nonzero()[0, 0])
        raise UnreachableWaypointError(
            f"the {what} leaves the arm's reach or joint limits at t = {t[s]:.3f} s: brush tip (x, y, z) = "
            f"{tuple(round(float(v), 4) for v in xyz[s])} m in the base frame; the robot config says "
            "on_unreachable=error (clamp would clamp and flag)"
        )
    return joints[:, 0].numpy(), int(flagged.sum())


def check_joint_limits(joints: np.ndarray, writer_cfg: WriterConfig) -> None:
    lim = writer_cfg.geometry.limits().double().numpy()
    low, high = joints[:, :3] < lim[:, 0] - LIMIT_TOL, joints[:, :3] > lim[:, 1] + LIMIT_TOL
    if low.any() or high.any():
        s, j = (int(i) for i in np.argwhere(low | high)[0])
        raise UnreachableWaypointError(
            f"joint j{j + 1} = {math.degrees(joints[s, j]):.2f} deg at sample {s} is outside its limits "
            f"{tuple(round(math.degrees(v), 2) for v in lim[j])} deg"
        )


def _peak_speed(joints: np.ndarray, rate: float) -> float:
    return float(np.abs(np.diff(joints, axis=0)).max() * rate) if len(joints) > 1 else 0.0


def check_joint_speed(traj: Trajectory, writer_cfg: WriterConfig) -> None:
    limit = math.radians(writer_cfg.geometry.max_joint_speed_deg_s)
    speeds = traj.joint_speeds
    if len(speeds) and speeds.max() > limit * (1 + 1e-9):
        s, j = (int(i) for i in np.argwhere(speeds > limit * (1 + 1e-9))[0])
        raise JointSpeedError(
            f"joint j{j + 1} would turn at {math.degrees(speeds[s, j]):.1f} deg/s between t = {traj.t[s]:.3f} and "
            f"{traj.t[s + 1]:.3f} s, above the arm's maximum {writer_cfg.geometry.max_joint_speed_deg_s:g} deg/s "
            "(robot.geometry.max_joint_speed_deg_s): write slower (a lower speed_m_s or a longer duration_s)"
        )


def _stroke_path(waypoints: np.ndarray, writer_cfg: WriterConfig) -> np.ndarray:
    """(N, 3) action-space waypoints -> (F, 3) the writer's spline through them, base frame."""
    wp = torch.as_tensor(np.asarray(waypoints), dtype=torch.float64)[None]
    return writer_cfg.board.to_base(dense_path(wp, FINE_SAMPLES, writer_cfg.interpolation))[0].numpy()


@dataclass
class _Move:
    kind: str
    stroke: int
    pen: int
    t: np.ndarray
    joints: np.ndarray
    clamped: int
    length: float
    end: np.ndarray  # base-frame point where it ends


def _stroke_move(
    fine: np.ndarray, k: int, law: TimeLaw, writer_cfg: WriterConfig, kind: str = "stroke", what: str = "stroke"
) -> _Move:
    length = float(_arc(fine)[-1])
    # a stroke that does not move still gets one control period, so it has a start and an end
    duration = max(
        float(law.duration_s) if law.duration_s is not None and kind == "stroke" else length / law.speed_m_s, law.period
    )
    t, xyz = _timed(fine, duration, law.control_rate_hz, law.profile, law.max_samples)
    joints, clamped = _joints(xyz, t, writer_cfg, what)
    return _Move(kind, k, PEN_DOWN, t, joints, clamped, length, fine[-1])


def _air_move(
    a: np.ndarray, b: np.ndarray, kind: str, k: int, travel: Travel, law: TimeLaw, writer_cfg: WriterConfig
) -> _Move:
    """A straight move in the air from ``a`` to ``b`` (base frame), slowed until every joint keeps
    under the arm's maximum speed (joint speed scales as 1 / duration on a fixed path)."""
    fine = np.stack([a, b])
    length = float(np.linalg.norm(b - a))
    duration = max(length / travel.speed_m_s, law.period)
    limit = math.radians(writer_cfg.geometry.max_joint_speed_deg_s)
    what = f"{kind} move before stroke {k}" if kind != "lift" else f"lift after stroke {k}"
    for _ in range(8):
        t, xyz = _timed(fine, duration, law.control_rate_hz, travel.profile, law.max_samples)
        joints, clamped = _joints(xyz, t, writer_cfg, what)
        peak = _peak_speed(joints, law.control_rate_hz)
        if peak <= limit:
            break
        duration *= peak / (limit * SPEED_MARGIN)
    return _Move(kind, k, PEN_UP, t, joints, clamped, length, b)


def _assemble(moves: list[_Move], writer_cfg: WriterConfig, law: TimeLaw) -> Trajectory:
    """Moves -> one trajectory: each move's first sample is the previous move's last, kept once."""
    ts, qs, pens, strokes, segments = [], [], [], [], []
    offset, clamped = 0.0, 0
    for i, m in enumerate(moves):
        skip = 0 if i == 0 else 1
        pen = np.full(len(m.t), m.pen, np.int8)
        if m.kind == "lower":
            pen[-1] = PEN_DOWN  # its end touches the paper
        ts.append(m.t[skip:] + offset)
        qs.append(m.joints[skip:])
        pens.append(pen[skip:])
        strokes.append(np.full(len(m.t) - skip, m.stroke, np.int64))
        segments.append(
            {
                "kind": m.kind,
                "stroke": m.stroke,
                "pen": m.pen,
                "start_s": round(offset, 6),
                "end_s": round(offset + float(m.t[-1]), 6),
                "length_m": round(m.length, 6),
            }
        )
        offset += float(m.t[-1])
        clamped += m.clamped
    t = np.round(np.concatenate(ts) * law.control_rate_hz) / law.control_rate_hz  # exact k / rate
    joints3 = np.concatenate(qs)
    tip = forward_kinematics_warp(torch.from_numpy(joints3)[None].float(), writer_cfg.geometry)[0].double().numpy()
    j4 = np.full((len(t), 1), math.radians(writer_cfg.geometry.j4))
    joints = np.concatenate([joints3, j4], axis=1)
    check_joint_limits(joints, writer_cfg)  # every sample the arm is sent, whatever IK said
    on_paper = sum(m.length for m in moves if m.kind == "stroke")
    traj = Trajectory(
        t, joints, tip, on_paper, float(t[-1]), clamped, np.concatenate(pens), np.concatenate(strokes), segments
    )
    check_joint_speed(traj, writer_cfg)
    return traj


def stroke_trajectory(waypoints: np.ndarray, writer_cfg: WriterConfig, law: TimeLaw | None = None) -> Trajectory:
    """One stroke: (N, 3) waypoints in action space -> joint angles at the control rate, pen down.

    The brush covers the path in ``law.duration_s`` or at a mean speed of ``law.speed_m_s`` along
    it; samples lie at k / rate, the last one the first at or after the end, holding the last waypoint.
    """
    law = law or TimeLaw()
    return _assemble([_stroke_move(_stroke_path(waypoints, writer_cfg), 0, law, writer_cfg)], writer_cfg, law)


def character_trajectory(
    strokes: list[np.ndarray], writer_cfg: WriterConfig, law: TimeLaw | None = None, travel: Travel | None = None
) -> Trajectory:
    """Several strokes, in the order given, as one trajectory that starts and ends in the air.

    Per stroke: lower from the safe height to the paper above its first waypoint, press to that
    waypoint's depth, write it (``law``; ``law.duration_s`` is per stroke), rise to the surface,
    lift to the safe height; between strokes, move across at the safe height.
    """
    law, travel = law or TimeLaw(), travel or Travel()
    if not len(strokes):
        raise ValueError("a character trajectory needs at least one stroke")
    up = np.array([0.0, 0.0, travel.lift_m])
    moves: list[_Move] = []

    def left() -> TimeLaw:  # the law with the samples the moves so far leave of its max_samples
        return replace(law, max_samples=law.max_samples - sum(len(m.t) - 1 for m in moves))

    for k, wps in enumerate(strokes):
        fine = _stroke_path(wps, writer_cfg)
        start, end = fine[0], fine[-1]
        surface_in, surface_out = start * [1, 1, 0], end * [1, 1, 0]
        if k > 0:
            moves.append(_air_move(moves[-1].end, surface_in + up, "travel", k, travel, left(), writer_cfg))
        moves.append(_air_move(surface_in + up, surface_in, "lower", k, travel, left(), writer_cfg))
        if start[2] < 0:
            moves.append(
                _stroke_move(np.stack([surface_in, start]), k, left(), writer_cfg, "press", f"press into stroke {k}")
            )
        moves.append(_stroke_move(fine, k, left(), writer_cfg, what=f"stroke {k}"))
        if end[2] < 0:
            moves.append(
                _stroke_move(np.stack([end, surface_out]), k, left(), writer_cfg, "rise", f"rise out of stroke {k}")
            )
        moves.append(_air_move(surface_out, surface_out + up, "lift", k, travel, left(), writer_cfg))
    return _assemble(moves, writer_cfg, law)
