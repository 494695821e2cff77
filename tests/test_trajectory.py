"""envs/trajectory.py: strokes in order as one arm trajectory, the pen lifted between them, every
sample within the joint limits and every step within the arm's maximum joint speed."""

import math
from dataclasses import replace

import numpy as np
import pytest
import torch

from envs import ArmGeometry, UnreachableWaypointError, WriterConfig
from envs.trajectory import PEN_DOWN, PEN_UP, JointSpeedError, TimeLaw, Travel, character_trajectory

# three strokes far apart on the writing area, each pressing into the paper
STROKES = [
    np.array([[0.2, 0.2, 0.3], [0.4, 0.22, 0.4], [0.6, 0.2, 0.3]]),
    np.array([[0.5, 0.3, 0.2], [0.5, 0.55, 0.5], [0.48, 0.8, 0.1]]),
    np.array([[0.8, 0.6, 0.6], [0.7, 0.7, 0.4], [0.6, 0.85, 0.0]]),
]


def fk(joints: np.ndarray, geo) -> np.ndarray:
    """Forward kinematics in numpy (envs/kernels/fk.py's geometry), independent of the Warp kernel."""
    q1, q2, q3 = joints[:, 0], joints[:, 1], joints[:, 2]
    reach = geo.upper_arm * np.cos(q2) + geo.forearm * np.cos(q2 + q3) + geo.tool_offset
    height = geo.shoulder_height + geo.upper_arm * np.sin(q2) + geo.forearm * np.sin(q2 + q3) - geo.brush_length
    return np.stack([reach * np.cos(q1), reach * np.sin(q1), height], axis=1)


@pytest.fixture(scope="module")
def traj():
    return character_trajectory(STROKES, WriterConfig(), TimeLaw(control_rate_hz=100), Travel(lift_m=0.015))


def pen_down_blocks(pen: np.ndarray) -> list[tuple[int, int]]:
    edges = np.diff(np.concatenate([[0], (pen == PEN_DOWN).astype(int), [0]]))
    return list(zip(np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0]))


def test_pen_is_lifted_above_the_paper_between_strokes(traj):
    geo = WriterConfig().geometry
    z = fk(traj.joints, geo)[:, 2]  # where the joints put the brush, not what the planner meant
    up = traj.pen == PEN_UP
    assert up.sum() > 0 and (z[up] > 0).all()  # every sample in the air is above the surface
    assert (z[traj.pen == PEN_DOWN] < 1e-6).all()  # and every sample on the paper touches it
    travel = np.zeros(len(traj.t), bool)
    for seg in traj.segments:
        if seg["kind"] == "travel":
            travel |= (traj.t > seg["start_s"] + 1e-9) & (traj.t < seg["end_s"] - 1e-9)
    assert travel.any() and np.allclose(z[travel], 0.015, atol=1e-6)  # across at the safe height
    assert traj.pen[0] == PEN_UP and traj.pen[-1] == PEN_UP  # starts and ends in the air


def test_strokes_are_written_in_order(traj):
    board = WriterConfig().board
    blocks = pen_down_blocks(traj.pen)
    assert len(blocks) == len(STROKES)
    assert (np.diff(traj.stroke) >= 0).all()
    for k, (a, b) in enumerate(blocks):
        base = board.to_base(torch.tensor(STROKES[k])).numpy()
        contact = traj.tip[a:b]
        assert (traj.stroke[a:b] == k).all()
        # the k-th contact passes through the k-th stroke's first and last waypoints
        assert np.linalg.norm(contact - base[0], axis=1).min() < 1e-5
        assert np.linalg.norm(contact - base[-1], axis=1).min() < 1e-5
    kinds = [s["kind"] for s in traj.segments if s["stroke"] == 1]
    assert kinds == ["travel", "lower", "press", "stroke", "rise", "lift"]
    assert np.allclose(np.diff(traj.t), 0.01)


def test_joint_limits_and_joint_speed_at_every_sample(traj):
    geo = WriterConfig().geometry
    lim = geo.limits().double().numpy()
    assert ((traj.joints[:, :3] >= lim[:, 0]) & (traj.joints[:, :3] <= lim[:, 1])).all()
    assert traj.joint_speeds.max() <= math.radians(geo.max_joint_speed_deg_s)


def test_air_moves_slow_down_for_the_joint_speed_and_a_fast_stroke_is_an_error():
    slow_arm = WriterConfig(geometry=ArmGeometry(max_joint_speed_deg_s=15.0))
    fast = Travel(lift_m=0.02, speed_m_s=1.0)  # 1 m/s in the air would turn j1 far beyond 15 deg/s
    traj = character_trajectory(STROKES[:2], slow_arm, TimeLaw(speed_m_s=0.01), fast)
    assert traj.joint_speeds.max() <= math.radians(15.0)
    travel = next(s for s in traj.segments if s["kind"] == "travel")
    assert travel["end_s"] - travel["start_s"] > 2 * travel["length_m"] / fast.speed_m_s  # it was slowed
    with pytest.raises(JointSpeedError, match="above the arm's maximum 15 deg/s"):
        character_trajectory(STROKES[:1], slow_arm, TimeLaw(speed_m_s=0.5), fast)


def test_travel_out_of_reach_is_an_error_naming_the_move():
    with pytest.raises(
        UnreachableWaypointError,
        match="lower move before stroke 0 leaves the arm.s reach or joint limits at t = 0.000 s",
    ):
        character_trajectory(STROKES[:1], WriterConfig(), TimeLaw(), Travel(lift_m=0.5))
    clamp = replace(WriterConfig(), on_unreachable="clamp")
    traj = character_trajectory(STROKES[:1], clamp, TimeLaw(), Travel(lift_m=0.5))
    assert traj.clamped_samples > 0
