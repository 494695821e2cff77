import math

import numpy as np
import pytest
import torch
import warp as wp
from warp.autograd import gradcheck

from envs import Arm, ArmGeometry, BoardFrame, RobotWriter, ServoModel, UnreachableWaypointError, WriterConfig
from envs.arm import apply_servos, forward_kinematics_warp, inverse_kinematics
from envs.kernels.fk import forward_kinematics
from envs.path import dense_path


def test_fk_of_ik_returns_the_point(device):
    geo, board = ArmGeometry(), BoardFrame()
    g = torch.Generator().manual_seed(0)
    uvz = torch.rand(64, 50, 3, generator=g).to(device)  # random points of the writing volume
    target = board.to_base(uvz)
    joints, ok = inverse_kinematics(target, geo)
    assert bool(ok.all())
    tips = forward_kinematics_warp(joints, geo)
    err = (tips - target).norm(dim=-1).max().item()
    assert err < 1e-4 * board.side, err


def test_fk_of_ik_elsewhere_in_reach(device):
    """Not only the writing area: random points anywhere the arm reaches within its limits."""
    geo = ArmGeometry()
    g = torch.Generator().manual_seed(1)
    lim = geo.limits()
    joints = lim[:, 0] + (lim[:, 1] - lim[:, 0]) * torch.rand(4000, 3, generator=g)
    # the closed form is the elbow-up branch with the wrist in front of the shoulder: keep those poses
    wrist_r = geo.upper_arm * torch.cos(joints[:, 1]) + geo.forearm * torch.cos(joints[:, 1] + joints[:, 2])
    joints = joints[wrist_r > 0.005][None].to(device)
    assert joints.shape[1] > 2000
    points = forward_kinematics_warp(joints, geo)
    back, ok = inverse_kinematics(points, geo)
    assert bool(ok.all())
    again = forward_kinematics_warp(back, geo)
    assert (again - points).norm(dim=-1).max().item() < 1e-4 * BoardFrame().side


def test_unreachable_waypoint_is_an_error_naming_it():
    far = BoardFrame(centre=(0.6, 0.0))  # beyond upper arm + forearm + tool offset
    robot = RobotWriter(WriterConfig(board=far))
    action = torch.full((2, 18), 0.5)
    with pytest.raises(
        UnreachableWaypointError, match=r"stroke 0: brush target at waypoint 0 .*outside the arm's reach"
    ):
        robot.write(action)


def test_unreachable_path_names_the_waypoint_interval():
    # the area's far edge is out of reach, its near edge is not: only waypoints with small v are bad
    edge = BoardFrame(centre=(0.33, 0.0), side=0.06)
    arm = Arm(board=edge)
    ok_point, bad_point = torch.tensor([0.5, 1.0, 0.0]), torch.tensor([0.5, 0.0, 0.0])
    path = torch.stack([ok_point, ok_point, bad_point])[None]
    with pytest.raises(UnreachableWaypointError, match="waypoint 2"):
        arm.tip_path(path)


def test_unreachable_clamped_and_flagged():
    far = BoardFrame(centre=(0.6, 0.0))
    robot = RobotWriter(WriterConfig(board=far, on_unreachable="clamp"))
    out = robot.write(torch.full((3, 18), 0.5))
    assert out.flagged.all()
    near = RobotWriter(WriterConfig(on_unreachable="clamp")).write(torch.full((3, 18), 0.5))
    assert not near.flagged.any()


def test_joint_limits_checked():
    geo = ArmGeometry(j1_limits=(-5.0, 5.0))  # the base may barely turn
    arm = Arm(geometry=geo)
    side = torch.tensor([[[0.0, 0.5, 0.0]]])  # the area's left edge needs about 8 degrees of yaw
    with pytest.raises(UnreachableWaypointError):
        arm.tip_path(side)


def test_servo_noise_and_backlash_move_the_brush():
    joints = torch.linspace(0, 1, 40)[None, :, None].repeat(2, 1, 3)
    same = apply_servos(joints, ServoModel(), None)
    assert torch.equal(same, joints)
    noisy = apply_servos(joints, ServoModel(noise_deg=1.0), torch.Generator().manual_seed(0))
    assert 0.005 < (noisy - joints).std().item() < 0.03  # about one degree
    back = apply_servos(joints, ServoModel(backlash_deg=10.0), None)
    lag = joints - back
    # past the start the joint trails the command by half the dead band
    assert torch.allclose(lag[:, 20:], torch.full_like(lag[:, 20:], math.radians(5.0)), atol=1e-6)


def test_brush_goes_where_fk_puts_it():
    """With servo noise the written path is the FK of the noisy joints, not the commanded targets."""
    cfg = WriterConfig(servo=ServoModel(noise_deg=2.0))
    robot = RobotWriter(cfg)
    action = torch.rand(4, 18, generator=torch.Generator().manual_seed(0))
    tip, _ = robot.tip_path(action, torch.Generator().manual_seed(1))
    planned = dense_path(action.reshape(4, 6, 3), cfg.samples_per_segment, cfg.interpolation)
    assert (tip - planned).abs().max() > 1e-3
    tip_again, _ = robot.tip_path(action, torch.Generator().manual_seed(1))
    assert torch.equal(tip, tip_again)


def test_fk_kernel_gradcheck():
    wp.init()
    g = np.random.default_rng(0)
    q = wp.array(g.uniform(-0.5, 0.5, (3, 4, 3)).astype(np.float32), dtype=wp.vec3, requires_grad=True, device="cpu")
    out = wp.zeros((3, 4), dtype=wp.vec3, requires_grad=True, device="cpu")
    geo = ArmGeometry()
    ok = gradcheck(
        forward_kinematics,
        dim=(3, 4),
        inputs=[q, geo.shoulder_height, geo.upper_arm, geo.forearm, geo.tool_offset, geo.brush_length],
        outputs=[out],
        eps=1e-3,
        atol=1e-3,
        rtol=1e-2,
        raise_exception=False,
        show_summary=False,
        device="cpu",
    )
    assert ok


@pytest.mark.parametrize(
    "device",
    ["cpu", pytest.param("cuda", marks=pytest.mark.skipif(not torch.cuda.is_available(), reason="no CUDA device"))],
)
def test_fused_arm_path_is_the_op_by_op_path(device):
    """envs.kernels.arm_path (the GPU's one-kernel arm) against IK -> clamp -> Warp FK op by op: the same
    tip path to float32 rounding, the same out-of-reach samples (some targets here are out of reach),
    and the same gradient (float64: to 1e-10 absolute or relative)."""
    from envs.arm import arm_path_warp, forward_kinematics_warp, inverse_kinematics
    from envs.path import dense_path

    arm = Arm(on_unreachable="clamp")
    gen = torch.Generator().manual_seed(0)
    waypoints = torch.rand(256, 6, 3, generator=gen)
    waypoints[..., :2] = waypoints[..., :2] * 8 - 3.5  # far beyond the board: about 40% of the samples out of reach
    targets = dense_path(waypoints, 8).to(device)
    joints, _ = arm.joints_for(targets, 8, check=False)
    ops = arm.board.from_base(forward_kinematics_warp(joints, arm.geometry))
    _, reachable = inverse_kinematics(arm.board.to_base(targets), arm.geometry)
    tips, bad = arm_path_warp(targets, arm.geometry, arm.board)
    assert 0.05 < bad.float().mean() < 0.95 and torch.equal(bad, ~reachable)
    torch.testing.assert_close(tips[~bad], ops[~bad], rtol=0, atol=2e-5)
    # a clamped (stretched) arm sits where acos is steep (c3 near -1 or 1): float32 rounding grows there
    torch.testing.assert_close(tips, ops, rtol=0, atol=1e-3)
    x = targets.double().requires_grad_(True)
    y = targets.double().requires_grad_(True)
    w = torch.randn(tips.shape, generator=gen, dtype=torch.float64).to(device)
    (arm_path_warp(x, arm.geometry, arm.board)[0] * w).sum().backward()
    (
        arm.board.from_base(forward_kinematics_warp(arm.joints_for(y, 8, check=False)[0], arm.geometry)) * w
    ).sum().backward()
    # relative as well: near a stretched arm the gradient reaches the hundreds, where CUDA's float64 (FMA
    # contraction) differs from the op-by-op path by 1.2e-9 absolute, 8e-12 relative (H100)
    torch.testing.assert_close(x.grad, y.grad, rtol=1e-10, atol=1e-10)
