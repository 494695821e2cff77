import pytest
import torch

from envs import BrushConfig, RobotWriter, WriterConfig
from envs.brush import render, render_reference
from envs.env import iou
from envs.path import dense_path


def random_tips(n, samples=41, seed=0, device="cpu"):
    g = torch.Generator().manual_seed(seed)
    return torch.rand(n, samples, 3, generator=g).to(device)


@pytest.mark.parametrize("shape,launch", [("teardrop", "tiles"), ("disc", "tiles"), ("teardrop", "blocks")])
def test_kernel_matches_torch_reference(device, shape, launch):
    brush = BrushConfig(shape=shape, ink_launch=launch)
    tips = random_tips(16, device=device)
    ink = render(tips, brush, 32)
    ref = render_reference(tips, brush, 32)
    assert ink.shape == (16, 32, 32)
    assert ink.min() >= 0 and ink.max() <= 1
    assert (ink - ref).abs().max().item() < 1e-4


def test_binarised_image_from_the_ink_pass_is_ink_at_least_half(device):
    """render(binarised=True): brush_ink writes the binary image in the same pass; it is exactly
    (ink >= 0.5), the ink is the plain render's bit for bit, and the ink still carries the gradient."""
    brush = BrushConfig()
    tips = random_tips(64, seed=4, device=device).requires_grad_(True)
    ink, image = render(tips, brush, 32, binarised=True)
    assert torch.equal(image, (ink >= 0.5).to(ink.dtype)) and 0 < image.mean() < 1
    assert torch.equal(ink, render(tips, brush, 32)) and not image.requires_grad
    (grad,) = torch.autograd.grad(ink.square().sum(), tips)
    assert torch.isfinite(grad).all() and grad.abs().sum() > 0
    ref_ink, ref_image = render_reference(tips.detach(), brush, 32, binarised=True)
    assert torch.equal(ref_image, (ref_ink >= 0.5).to(ref_ink.dtype))


@pytest.mark.parametrize("resolution", [32, 64])
def test_culling_tiles_change_no_pixel_and_no_gradient(device, resolution):
    """The tiled brush and the brush in blocks (a thread block per stroke, its capsules in shared memory)
    against the full loop over every capsule: on the CPU the same soft ink, binarised pixels and gradient
    to the bit.  On a GPU, 65,536 strokes: the tiles' ink to the bit, the blocks' binarised pixels
    exactly and their soft ink within 1e-3 (another kernel, whose arithmetic CUDA's compiler may fuse
    into multiply-adds differently), and gradients to float32 rounding (the adjoint's atomic adds into a
    capsule's gradient run in the threads' order; measured on an H100, relative differences up to 1e-6)."""
    from dataclasses import replace

    from calligraphy.bench import random_actions

    n = 65536 if device == "cuda" and resolution == 32 else 256
    base = WriterConfig(resolution=resolution)
    actions = random_actions(n, base.n_waypoints, device, seed=3)
    full_loop = replace(base.brush, tile_px=(0, 0), ink_launch="tiles")
    full = RobotWriter(replace(base, brush=full_loop)).write(actions, check=False)
    small = actions[:64].clone().requires_grad_(True)
    full_grad = torch.autograd.grad(
        RobotWriter(replace(base, brush=full_loop)).write(small, check=False).ink.square().sum(), small
    )[0]
    launches = [dict(tile_px=t, ink_launch="tiles") for t in [(8, 8), (4, 4), (32, 1), (5, 3), (16, 64)]] + [
        dict(ink_launch="blocks")
    ]
    for launch in launches:
        writer = RobotWriter(replace(base, brush=replace(base.brush, **launch)))
        out = writer.write(actions, check=False)
        assert torch.equal(out.image, full.image), launch
        if device == "cpu" or launch["ink_launch"] == "tiles":
            assert torch.equal(out.ink, full.ink), launch
        else:
            assert (out.ink - full.ink).abs().max() <= 1e-3, launch
        grad = torch.autograd.grad(writer.write(small, check=False).ink.square().sum(), small)[0]
        if device == "cpu":
            assert torch.equal(grad, full_grad), launch
        else:
            torch.testing.assert_close(
                grad,
                full_grad,
                rtol=1e-5,
                atol=1e-5 * float(full_grad.abs().max()),
                msg=lambda m, launch=launch: f"{launch}: {m}",
            )
    assert full.image.sum() > 0.05 * full.image.numel()  # strokes that ink the page, not empty images


@pytest.mark.parametrize("tile", [(4, 4), (8, 8), (5, 3)])
def test_tile_lists_hold_exactly_the_capsules_that_reach_the_tile(tile):
    """brush_tiles' list of a tile: every capsule whose culling box reaches one of the tile's pixel
    centres, in index order, none else; its count; and, for a tile more capsules reach than a list
    holds, the count that sends brush_ink to the ranges (both cases occur on these strokes)."""
    from calligraphy.bench import random_actions
    from envs import warp_bridge
    from envs.brush import _culling, capsule_inputs, ink_kernels, stroke_inputs
    from envs.kernels.brush import CAPSULE_FIELDS, TILE_LIST

    base = WriterConfig()
    tip, _ = RobotWriter(base).tip_path(random_actions(64, base.n_waypoints, "cpu", seed=5), None, False)
    path, _ = stroke_inputs(tip, base.brush)
    b, s = path.shape[:2]
    size = base.resolution
    k = ink_kernels(path.dtype, path.device)
    caps = torch.empty((b, 2 * s - 1, CAPSULE_FIELDS))
    warp_bridge.launch(
        k.brush_capsules,
        dim=(b, 2 * s - 1),
        inputs=capsule_inputs(k, path, base.brush, base.brush.edge_px / size, caps),
        device=path.device,
    )
    tiles = _culling(k, caps, s, tile, size)
    ny, nx = tiles.counts.shape[1:]
    box = caps[..., 10:14]
    centre = lambda i: (i + 0.5) / size  # noqa: E731  (pixel centres, as the kernels place them)
    listed = overflow = 0
    for ty in range(ny):
        for tx in range(nx):
            lo_x, lo_y = centre(tx * tile[0]), centre(ty * tile[1])
            hi_x, hi_y = centre(min(tx * tile[0] + tile[0], size) - 1), centre(min(ty * tile[1] + tile[1], size) - 1)
            reach = (box[..., 0] <= hi_x) & (box[..., 2] >= lo_x) & (box[..., 1] <= hi_y) & (box[..., 3] >= lo_y)
            counts = tiles.counts[:, ty, tx]
            assert torch.equal(counts, reach.sum(1).int())
            for i in range(b):
                n = int(counts[i])
                if n <= TILE_LIST:
                    listed += n > 0
                    assert tiles.lists[i, ty * nx + tx, :n].long().tolist() == reach[i].nonzero().flatten().tolist()
                else:
                    overflow += 1
    assert listed > 0 and overflow > 0


def test_width_linear_in_press():
    """A horizontal stroke at constant press: the inked width grows linearly with z."""
    brush = BrushConfig(shape="disc", r_min=0.02, r_max=0.2)
    widths = []
    for z in (0.0, 0.25, 0.5, 0.75, 1.0):
        path = torch.tensor([[[0.2, 0.5, z], [0.8, 0.5, z]]])
        ink = render(path, brush, 256)[0]
        widths.append((ink[:, 128] >= 0.5).sum().item() / 256)
    expect = [2 * brush.radius(torch.tensor(z)).item() for z in (0.0, 0.25, 0.5, 0.75, 1.0)]
    for w, e in zip(widths, expect):
        assert abs(w - e) < 2.5 / 256
    assert brush.press_for_radius(brush.radius(torch.tensor(0.3))).item() == pytest.approx(0.3)


def test_teardrop_tail_trails_the_motion():
    """Moving right, the teardrop's tail sticks out to the left of the start, not past the end."""
    tear, disc = BrushConfig(shape="teardrop", tail_length=2.0), BrushConfig(shape="disc")
    path = torch.tensor([[[0.4, 0.5, 0.3], [0.6, 0.5, 0.3]]])
    t, d = render(path, tear, 128)[0] >= 0.5, render(path, disc, 128)[0] >= 0.5
    cols_t, cols_d = t.any(0).nonzero()[:, 0], d.any(0).nonzero()[:, 0]
    assert cols_t.min() < cols_d.min() - 3  # a point entering from the left
    assert abs(cols_t.max().item() - cols_d.max().item()) <= 1  # the end is the disc's round end
    assert t.sum() > d.sum()


def test_soft_edges_binarise_at_the_outline():
    brush = BrushConfig(shape="disc")
    path = torch.tensor([[[0.5, 0.5, 0.5], [0.5, 0.5, 0.5]]])
    ink = render(path, brush, 64)[0]
    soft = ((ink > 0) & (ink < 1)).sum().item()
    assert soft > 0  # an anti-aliased rim
    r = brush.radius(torch.tensor(0.5)).item() * 64
    assert abs((ink >= 0.5).sum().item() - 3.14159 * r * r) < 2 * 3.14159 * r  # within a rim's width


def test_spline_passes_through_waypoints():
    wps = torch.rand(5, 6, 3, generator=torch.Generator().manual_seed(0))
    for interp in ("catmull_rom", "linear"):
        dense = dense_path(wps, 8, interp)
        assert dense.shape == (5, 41, 3)
        assert torch.allclose(dense[:, ::8], wps, atol=1e-6)
    with pytest.raises(ValueError, match="unknown interpolation"):
        dense_path(wps, 8, "bezier")


def test_camera_path_agrees_with_fast_path():
    g = torch.Generator().manual_seed(0)
    actions = torch.rand(48, 18, generator=g)
    fast = RobotWriter(WriterConfig(path="fast")).write(actions).image
    cam = RobotWriter(WriterConfig(path="camera")).write(actions).image
    assert cam.shape == fast.shape == (48, 1, 32, 32)
    assert iou(fast, cam).mean().item() >= 0.9


def test_camera_without_projection_agrees_too():
    from envs import CameraConfig

    actions = torch.rand(16, 18, generator=torch.Generator().manual_seed(1))
    fast = RobotWriter(WriterConfig()).write(actions).image
    cam = RobotWriter(WriterConfig(path="camera", camera=CameraConfig(project=False))).write(actions).image
    assert iou(fast, cam).mean().item() >= 0.9


def test_bad_actions_are_named():
    robot = RobotWriter()
    with pytest.raises(ValueError, match=r"shape \(batch, 18\)"):
        robot.write(torch.rand(4, 17))
    with pytest.raises(ValueError, match=r"shape \(batch, 18\)"):
        robot.write(torch.rand(18))
    bad = torch.rand(4, 18)
    bad[2, 7] = 1.5
    with pytest.raises(ValueError, match=r"action\[2, 7\] = 1.5 \(waypoint 2, y\) is outside \[0, 1\]"):
        robot.write(bad)
    bad[2, 7] = float("nan")
    with pytest.raises(ValueError, match="finite"):
        robot.write(bad)


def test_bad_configs_are_named():
    with pytest.raises(ValueError, match="unknown brush shape"):
        BrushConfig(shape="square")
    with pytest.raises(ValueError, match="r_min < r_max"):
        BrushConfig(r_min=0.3, r_max=0.1)
    with pytest.raises(ValueError, match="tile_px must be"):
        BrushConfig(tile_px=(8, 0))
    with pytest.raises(ValueError, match="unknown brush ink_launch 'tile'"):
        BrushConfig(ink_launch="tile")
    with pytest.raises(ValueError, match="unknown writing path"):
        WriterConfig(path="slow")
    with pytest.raises(ValueError, match=r"unknown brush setting\(s\) \['size'\]"):
        WriterConfig.from_dict({"brush": {"size": 3}})


def test_blocks_fall_back_to_tiles_where_shared_memory_is_too_small():
    """A stroke's capsules and cell masks live in a block's shared memory: for a large image ``auto``
    takes the tiles (the same ink) and an explicit ``blocks`` says why it cannot."""
    from envs.brush import ink_launch

    assert ink_launch(BrushConfig(), "cpu", 41, 32) == "blocks"
    assert ink_launch(BrushConfig(), "cuda", 41, 256) == "blocks"  # the camera path's board
    assert ink_launch(BrushConfig(), "cpu", 41, 1024) == "tiles"
    with pytest.raises(ValueError, match="1024 x 1024 image of 41 path samples needs .* bytes of shared memory"):
        ink_launch(BrushConfig(ink_launch="blocks"), "cpu", 41, 1024)
    tips = random_tips(2)
    assert torch.equal(
        render(tips, BrushConfig(), 1024)[:, ::32, ::32],
        render(tips, BrushConfig(ink_launch="tiles"), 1024)[:, ::32, ::32],
    )
