"""The differentiable writer: the Warp kernels' adjoints against finite differences (float64) and
against torch autograd of the plain-torch twin; CUDA against CPU; the forward ink unchanged."""

from pathlib import Path

import pytest
import torch

from envs import BrushConfig, RobotWriter, WriterConfig
from envs.arm import ArmGeometry, forward_kinematics_warp
from envs.brush import render, render_reference


def _tips(n, samples, seed, dtype=torch.float64):
    """Random brush paths inside the image, pressed lightly enough to leave paper around them."""
    g = torch.Generator().manual_seed(seed)
    t = torch.rand(n, samples, 3, generator=g, dtype=dtype)
    t[..., :2] = 0.2 + 0.6 * t[..., :2]
    t[..., 2] = 0.05 + 0.3 * t[..., 2]
    return t


def test_fk_kernel_gradcheck_float64():
    joints = (
        torch.rand(2, 5, 3, generator=torch.Generator().manual_seed(0), dtype=torch.float64) - 0.5
    ).requires_grad_()
    assert torch.autograd.gradcheck(lambda q: forward_kinematics_warp(q, ArmGeometry()), (joints,))


def test_spline_ik_fk_gradcheck_float64():
    """actions -> dense spline -> board -> closed-form IK -> Warp FK -> tip path, in float64."""
    robot = RobotWriter(WriterConfig())
    actions = (
        0.1 + 0.8 * torch.rand(2, 18, generator=torch.Generator().manual_seed(1), dtype=torch.float64)
    ).requires_grad_()
    assert torch.autograd.gradcheck(lambda a: robot.tip_path(a)[0], (actions,))


@pytest.mark.parametrize("shape", ["teardrop", "disc"])
def test_brush_gradcheck_float64(shape):
    brush = BrushConfig(shape=shape)
    tips = _tips(2, 7, seed=2).requires_grad_()
    assert torch.autograd.gradcheck(lambda t: render(t, brush, 12), (tips,), eps=1e-7, atol=1e-5)


@pytest.mark.parametrize("dtype", [torch.float64, torch.float32])
def test_brush_gradient_equals_torch_twin(dtype):
    """The kernels' adjoint equals autograd through render_reference (the same ink field in torch)."""
    brush = BrushConfig()
    tips = _tips(4, 17, seed=3, dtype=dtype).requires_grad_()
    weights = torch.rand(4, 24, 24, generator=torch.Generator().manual_seed(4), dtype=dtype)
    (g_warp,) = torch.autograd.grad((render(tips, brush, 24) * weights).sum(), tips)
    (g_ref,) = torch.autograd.grad((render_reference(tips, brush, 24) * weights).sum(), tips)
    assert g_warp.abs().max() > 1.0  # the ink does depend on the path
    tol = 1e-9 if dtype == torch.float64 else 2e-3 * float(g_ref.abs().max())
    assert (g_warp - g_ref).abs().max().item() < tol


def test_whole_write_gradcheck_float64():
    """actions -> soft ink through spline, IK, Warp FK and the Warp brush, at a small resolution."""
    robot = RobotWriter(WriterConfig(resolution=10, samples_per_segment=3))
    actions = torch.tensor(
        [[0.2, 0.3, 0.3, 0.35, 0.4, 0.5, 0.5, 0.5, 0.2, 0.65, 0.55, 0.4, 0.7, 0.7, 0.3, 0.8, 0.75, 0.1]],
        dtype=torch.float64,
    )
    actions.requires_grad_()
    assert torch.autograd.gradcheck(lambda a: robot.write(a).ink, (actions,), eps=1e-7, atol=1e-5)


def test_forward_ink_is_the_same_with_and_without_gradients(device):
    brush = BrushConfig()
    tips = _tips(32, 41, seed=5, dtype=torch.float32).to(device)
    plain = render(tips, brush, 32)
    with_grad = render(tips.clone().requires_grad_(), brush, 32)
    assert torch.equal(plain, with_grad.detach())


def test_image_stays_binary_and_straight_through_carries_the_ink_gradient():
    actions = (0.1 + 0.8 * torch.rand(3, 18, generator=torch.Generator().manual_seed(6))).requires_grad_()
    plain = RobotWriter(WriterConfig()).write(actions)
    assert not plain.image.requires_grad and plain.ink.requires_grad  # the paper's image is a step function
    assert set(plain.image.unique().tolist()) <= {0.0, 1.0}
    st = RobotWriter(WriterConfig(straight_through=True)).write(actions)
    assert torch.equal(st.image.detach(), plain.image)
    w = torch.rand_like(plain.ink)
    (g_ink,) = torch.autograd.grad((plain.ink * w).sum(), actions)
    (g_st,) = torch.autograd.grad((st.image * w).sum(), actions)
    assert g_ink.abs().max() > 0 and torch.allclose(g_ink, g_st)


# The CPU's gradient of a fixed batch, kept as a fixture: the CUDA test compares against it without
# compiling the CPU kernels (a GPU machine may have no warp-clang), and the CPU test keeps it true.
CPU_GRADIENT = Path(__file__).resolve().parent / "data" / "writer_gradient_cpu.pt"


def fixed_batch_gradient(device: str) -> torch.Tensor:
    """d(sum of the soft ink weighted by fixed weights) / d(actions) for 256 fixed strokes, on ``device``."""
    actions = 0.05 + 0.9 * torch.rand(256, 18, generator=torch.Generator().manual_seed(7))
    weights = torch.rand(256, 1, 32, 32, generator=torch.Generator().manual_seed(8))
    a = actions.to(device).requires_grad_()
    ink = RobotWriter(WriterConfig()).write(a).ink
    (g,) = torch.autograd.grad((ink * weights.to(device)).sum(), a)
    return g.cpu()


def test_cpu_gradient_of_the_fixed_batch_is_its_fixture():
    # made by: torch.save(fixed_batch_gradient("cpu"), CPU_GRADIENT)
    now, kept = fixed_batch_gradient("cpu"), torch.load(CPU_GRADIENT, weights_only=True)
    # another CPU's vector units may round otherwise (and so break a capsule tie): all but a few numbers within
    # 1e-5 of the scale, ten times tighter than the CUDA test asks of the GPU against them
    close = (now - kept).abs() <= 1e-5 * kept.abs().max()
    assert close.float().mean() >= 0.999, (close.float().mean(), (now - kept).abs().max())


@pytest.mark.skipif(not torch.cuda.is_available(), reason="no CUDA device")
def test_cuda_gradient_equals_cpu():
    """Same float32 kernels on both devices: gradients agree to 1e-4 of their scale (CUDA's fused
    multiply-adds and atomic-add order differ from the CPU's), all but a few numbers: where a pixel is
    at a tie between two capsules' distances, the other device's rounding can pick the other capsule,
    whose gradient differs.  Measured on an H100 (torch 2.11, warp 1.19): 99.83% of the 4,608 numbers
    within 1e-4 of the scale."""
    cpu, cuda = torch.load(CPU_GRADIENT, weights_only=True), fixed_batch_gradient("cuda")
    scale = cpu.abs().max()
    assert scale > 0
    # a pixel at a capsule tie may pick the other capsule on the other device: compare all but a few numbers
    close = (cpu - cuda).abs() <= 1e-4 * scale
    assert close.float().mean() > 0.995, (close.float().mean(), (cpu - cuda).abs().max())
