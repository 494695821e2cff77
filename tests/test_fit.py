"""calligraphy.fit: the skeleton start, gradient descent through the writer, the command line."""

import json

import cv2
import numpy as np
import pytest
import torch

from calligraphy.data import StrokeDataset
from calligraphy.fit import FitConfig, fit_strokes
from calligraphy.fit.__main__ import main as fit_main
from calligraphy.fit.skeleton import (
    distance_to_ink,
    exact_distance_transform,
    initial_waypoints,
    longest_path,
    thin,
    thin_checked,
    thin_fixed,
)
from calligraphy.writing.stroke import write_stroke
from calligraphy.writing.stroke_methods import RUNLESS_WAYPOINTS


def _line_image(size=32, width=5, a=(6, 8), b=(25, 22)):
    img = np.zeros((size, size), np.uint8)
    cv2.line(img, a, b, 1, width)
    return torch.from_numpy(img).float()[None, None]


def test_thinning_leaves_a_one_pixel_path_between_the_line_ends():
    img = _line_image()
    skel = thin(img[:, 0])[0]
    assert 0 < skel.sum() < (img > 0).sum() / 3
    path = longest_path(skel.numpy())
    ends = {tuple(path[0].astype(int)), tuple(path[-1].astype(int))}
    # thinning eats into a line's round caps: its ends lie within the line's width of the drawn ends
    assert any(np.hypot(x - 6, y - 8) <= 5 for x, y in ends) and any(np.hypot(x - 25, y - 22) <= 5 for x, y in ends)
    steps = np.abs(np.diff(path, axis=0)).max(axis=1)
    assert (steps == 1).all()  # 8-connected, in order


def _zhang_suen(img: np.ndarray) -> np.ndarray:
    """Zhang & Suen (1984) as the paper states it, pixel by pixel: the reference for ``thin``'s look-up tables."""
    img = np.pad(img.astype(np.uint8), 1)
    while True:
        changed = False
        for first in (True, False):
            remove = []
            for y, x in zip(*np.nonzero(img)):
                p = [img[y - 1, x], img[y - 1, x + 1], img[y, x + 1], img[y + 1, x + 1],
                     img[y + 1, x], img[y + 1, x - 1], img[y, x - 1], img[y - 1, x - 1]]  # fmt: skip
                transitions = sum(p[i] == 0 and p[(i + 1) % 8] == 1 for i in range(8))
                a, b = (p[0] * p[2] * p[4], p[2] * p[4] * p[6]) if first else (p[0] * p[2] * p[6], p[0] * p[4] * p[6])
                if 2 <= sum(p) <= 6 and transitions == 1 and a == 0 and b == 0:
                    remove.append((y, x))
            for y, x in remove:
                img[y, x] = 0
            changed |= bool(remove)
        if not changed:
            return img[1:-1, 1:-1].astype(bool)


def _blobs(n: int, size: int, seed: int) -> torch.Tensor:
    seeds = torch.rand(n, 1, size, size, generator=torch.Generator().manual_seed(seed)) < 0.15
    return torch.nn.functional.max_pool2d(seeds.float(), 5, 1, 2)[:, 0]


def test_thinning_is_zhang_suen_and_the_fixed_count_says_whether_it_settled(device):
    """``thin`` (torch, the host's) against the definition; ``thin_fixed`` (Warp, on each device) against ``thin``."""
    blobs = _blobs(12, 20, 0)
    skel = thin(blobs)
    for i in range(len(blobs)):
        assert np.array_equal(skel[i].numpy(), _zhang_suen(blobs[i].numpy())), i
    fixed, settled = thin_fixed(blobs.to(device), 11)  # the bound thin_checked uses for 20 px
    fixed, settled = fixed.cpu(), settled.cpu()
    assert torch.equal(fixed, skel) and settled.all()
    few, settled = thin_fixed(blobs.to(device), 2)
    assert not settled.all() and torch.equal(few.cpu()[settled.cpu()], skel[settled.cpu()])
    square = torch.ones(1, 20, 20, device=device)
    assert not thin_fixed(square, 3)[1].item() and thin_fixed(square, 11)[1].item()
    assert torch.equal(thin_fixed(square, 11)[0].cpu(), thin(square.cpu()))
    skeletons, settled = thin_checked(blobs.to(device))
    assert settled.all() and torch.equal(skeletons.cpu(), skel)


@pytest.mark.parametrize("size", [17, 32, 64])
def test_the_torch_distance_transform_is_opencvs(size, device):
    blobs = _blobs(6, size, size) > 0.5
    blobs[0] = False  # no ink: OpenCV's far value
    blobs[1] = False
    blobs[1, size // 2, 3] = True  # one ink pixel: the distances are the plain Euclidean ones
    ref = distance_to_ink(blobs[:, None].float())[:, 0] * size
    ours = exact_distance_transform(blobs.to(device), chunk_elements=size**3).cpu()
    torch.testing.assert_close(ours, ref, rtol=1e-5, atol=1e-4)
    torch.testing.assert_close(
        distance_to_ink(blobs[:, None].float().to(device)).cpu()[:, 0] * size, ref, rtol=1e-5, atol=1e-4
    )
    ys, xs = torch.meshgrid(torch.arange(size), torch.arange(size), indexing="ij")
    torch.testing.assert_close(ref[1], torch.hypot(ys - size // 2.0, xs - 3.0).float(), rtol=1e-5, atol=1e-4)


def test_initial_waypoints_follow_the_skeleton_and_read_the_width():
    wps, _ = initial_waypoints(torch.cat([_line_image(width=3), _line_image(width=7)]), 6, 0.012, 0.2)
    assert wps.shape == (2, 6, 3) and wps.min() >= 0 and wps.max() <= 1
    assert wps[1, :, 2].mean() > wps[0, :, 2].mean()  # the thicker line asks for a deeper press


def test_a_fitted_stroke_improves_on_its_start():
    ds = StrokeDataset(split="test", max_per_class=40)
    images = ds.images[torch.tensor([0, len(ds) // 2, len(ds) - 1])]
    result = fit_strokes(images, config=FitConfig(steps=40))
    assert (result.iou > result.start_iou + 0.05).all(), (result.start_iou, result.iou)
    assert result.iou.mean() > 0.85
    assert result.actions.shape == (3, 18) and result.actions.min() >= 0 and result.actions.max() <= 1


@pytest.mark.parametrize("fill, problem", [(0.0, "no ink"), (1.0, "no paper")])
def test_fit_refuses_an_image_with_nothing_to_fit(fill, problem):
    with pytest.raises(ValueError, match=problem):
        fit_strokes(torch.full((2, 1, 32, 32), fill))
    with pytest.raises(ValueError, match="must be"):
        fit_strokes(torch.zeros(2, 32, 32))


def _png(path, array):
    cv2.imwrite(str(path), array)
    return path


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda d: _png(d / "white.png", np.full((40, 40), 255, np.uint8)), "empty image"),
        (lambda d: _png(d / "black.png", np.zeros((40, 40), np.uint8)), "empty image"),
        (lambda d: (d / "broken.png").write_bytes(b"not a png") and d / "broken.png", "not a readable image"),
        (lambda d: d / "missing.png", "not found"),
    ],
)
def test_fit_image_errors_write_nothing(tmp_path, capsys, make, message):
    image = make(tmp_path)
    before = sorted(p.name for p in tmp_path.iterdir())
    assert fit_main(["--image", str(image)]) == 1
    err = capsys.readouterr().err
    assert err.startswith("error: ") and message in err
    assert sorted(p.name for p in tmp_path.iterdir()) == before


def test_fit_folder_without_images_is_an_error(tmp_path, capsys):
    (tmp_path / "j").mkdir()
    assert fit_main(["--folder", str(tmp_path), "--json"]) == 1
    assert "holds no images" in capsys.readouterr().err
    assert [p.name for p in tmp_path.iterdir()] == ["j"]


def test_fit_image_writes_what_write_py_writes(tmp_path, capsys):
    big = np.full((120, 160), 255, np.uint8)
    cv2.line(big, (20, 30), (140, 90), 0, 12)
    image = _png(tmp_path / "stroke.png", big)
    assert fit_main(["--image", str(image), "--steps", "30"]) == 0
    summary = json.loads(capsys.readouterr().out)
    record = json.loads((tmp_path / "stroke_write" / "waypoints.json").read_text())
    assert record["method"] == "fit" and len(record["waypoints"]) == RUNLESS_WAYPOINTS
    assert summary["iou"] > 0.8 and summary["iou"] == record["written"]["iou"]
    assert (tmp_path / "stroke_write" / "joints.csv").read_text().startswith("t_s,j1_rad")
    with pytest.raises(Exception, match="no checkpoint"):
        write_stroke(tmp_path, image, method="fit")


def test_fit_split_reports_every_class(capsys):
    assert fit_main(["--split", "test", "--limit", "1", "--steps", "5", "--json", "--device", "cpu"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out["fit"]) == {"j", "l", "h", "s", "e", "k", "all"} and out["strokes"] == 6
    assert out["fit"]["all"]["iou"] >= out["start"]["all"]["iou"]


def test_cem_refiner_never_loses_and_can_gain():
    images = StrokeDataset(split="test", max_per_class=40).images[:4]
    plain = fit_strokes(images, config=FitConfig(steps=5))
    refined = fit_strokes(images, config=FitConfig(steps=5, cem_iterations=3, cem_samples=32))
    assert (refined.iou >= plain.iou - 1e-6).all() and refined.iou.mean() > plain.iou.mean()
