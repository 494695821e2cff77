"""The stroke data set: counts, split, determinism, images, oracle waypoints, image folders, build."""

from __future__ import annotations

import json
import runpy
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch

from calligraphy.data import (
    DATA_DIR,
    DEFAULT_CLASSES,
    STROKE_TYPES,
    StrokeDataset,
    load_image_folder,
    load_records,
    resolve_classes,
)
from calligraphy.data.stats import split_stats

REPO = Path(__file__).resolve().parents[1]
SHARED_DATA = REPO.parent / "shared" / "data"
HANZI_TGZ = SHARED_DATA / "hanzi-writer-data-2.0.1.tgz"
CNCHAR_TGZ = SHARED_DATA / "cnchar-order-3.2.6.tgz"


@pytest.fixture(scope="module")
def train():
    return StrokeDataset(split="train")


@pytest.fixture(scope="module")
def test_split():
    return StrokeDataset(split="test")


def test_records_counts():
    records = load_records()
    assert len(records) == 72547
    assert len(np.unique(records.char_codes)) == 6807
    assert sum(records.counts().values()) == len(records)
    r = records[0]
    assert r.path.startswith("M ") and r.path.endswith("Z")
    assert r.median.shape[1] == 2 and r.type in STROKE_TYPES


def test_stroke_types_and_defaults():
    names = {k: v.name for k, v in STROKE_TYPES.items()}
    assert len(STROKE_TYPES) == 26  # cnchar-order 3.2.6 defines a..z ('d' is 点2)
    assert [names[c] for c in DEFAULT_CLASSES] == ["横", "捺", "竖提", "撇", "横撇/横钩", "点"]
    assert resolve_classes(["横", "l", "竖提", "撇", "横钩", "k"]) == DEFAULT_CLASSES
    assert resolve_classes("all") == tuple(STROKE_TYPES)
    assert resolve_classes("j,横撇") == ("j", "e")


def test_unknown_class_raises():
    with pytest.raises(ValueError, match=r"'bogus'.*valid classes: a \(横折折撇\)"):
        resolve_classes(["j", "bogus"])
    with pytest.raises(ValueError, match="bogus"):
        StrokeDataset(classes=["bogus"])


def test_default_stats_six_by_600():
    stats = split_stats()
    assert [r["letter"] for r in stats["classes"]] == list(DEFAULT_CLASSES)
    for r in stats["classes"]:
        assert r["total"] == 600 and r["train"] + r["test"] == 600
        assert 0.1 < r["test"] / 600 < 0.3
    assert stats["total"] == 3600


def test_stats_cli_json(monkeypatch, capsys):
    # python -m calligraphy.data, run in this process (a new one would import torch again: 3 s of CPU)
    monkeypatch.setattr(sys, "argv", ["calligraphy.data", "stats", "--json", "--classes", "j,撇", "--seed", "1"])
    with pytest.raises(SystemExit) as done:
        runpy.run_module("calligraphy.data", run_name="__main__", alter_sys=True)
    assert done.value.code == 0
    stats = json.loads(capsys.readouterr().out)
    assert [(r["letter"], r["name"], r["total"]) for r in stats["classes"]] == [("j", "横", 600), ("s", "撇", 600)]


def test_all_types_full_counts():
    records = load_records()
    stats = split_stats(classes="all", max_per_class=None)
    counts = records.counts()
    assert [r["letter"] for r in stats["classes"]] == list(STROKE_TYPES)
    for r in stats["classes"]:
        assert r["total"] == counts[r["letter"]] == r["available"]
    assert stats["total"] == len(records)


def test_split_by_character(train, test_split):
    assert not set(train.chars) & set(test_split.chars)
    assert len(train) + len(test_split) == 3600
    full = StrokeDataset(classes="all", max_per_class=None, split="test")
    assert not set(full.chars) & set(StrokeDataset(classes="all", max_per_class=None, split="train").chars)


def test_deterministic(train):
    again = StrokeDataset(split="train")
    assert np.array_equal(train.record_indices, again.record_indices)
    assert torch.equal(train.images, again.images) and torch.equal(train.labels, again.labels)
    other = StrokeDataset(split="train", seed=1)
    assert set(train.chars) != set(other.chars)
    assert not np.array_equal(train.record_indices, other.record_indices)


def test_images(train):
    x = train.images
    assert x.shape == (len(train), 1, 32, 32) and x.dtype == torch.float32
    assert set(torch.unique(x).tolist()) == {0.0, 1.0}
    assert (x.flatten(1).sum(1) > 0).all()  # every stroke leaves ink
    assert train.labels.dtype == torch.long and set(train.labels.tolist()) == set(range(6))
    img, label = train[0]
    assert img.shape == (1, 32, 32) and int(label) == int(train.labels[0])
    assert train.class_names == ("横", "捺", "竖提", "撇", "横撇/横钩", "点")
    assert len(train.chars) == len(train.stroke_index) == len(train.medians) == len(train)
    big = StrokeDataset(split="test", resolution=64, max_per_class=20)
    assert big.images.shape[-2:] == (64, 64)


def test_crop_fills_margin_and_centres():
    ds = StrokeDataset(split="all", resolution=64, max_per_class=50, margin=0.125)
    res = 64
    for img in ds.images[:, 0].numpy():
        rows, cols = np.nonzero(img)
        lo, hi = 0.125 * res - 1.5, (1 - 0.125) * res + 1.5
        assert rows.min() >= lo and cols.min() >= lo and rows.max() + 1 <= hi and cols.max() + 1 <= hi
        long_side = max(rows.max() + 1 - rows.min(), cols.max() + 1 - cols.min())
        assert abs(long_side - 0.75 * res) <= 3
        assert abs((rows.min() + rows.max() + 1) / 2 - res / 2) <= 2
        assert abs((cols.min() + cols.max() + 1) / 2 - res / 2) <= 2


def test_char_box_frame():
    ds = StrokeDataset(split="all", normalisation="char_box", resolution=64, max_per_class=30)
    records = load_records()
    for k, i in enumerate(ds.record_indices[:30]):
        m = records.median(int(i))
        assert np.allclose(ds.medians[k][:, 0], m[:, 0] / 1024, atol=1e-6)
        assert np.allclose(ds.medians[k][:, 1], (900 - m[:, 1]) / 1024, atol=1e-6)


def test_oracle_waypoints_on_ink():
    ds = StrokeDataset(split="test", resolution=32)
    wp = ds.oracle_waypoints(n=6, r_min=0.01, r_max=0.2)
    assert wp.shape == (len(ds), 6, 3) and wp.dtype == torch.float32
    assert wp.min() >= 0 and wp.max() <= 1
    hw = ds.half_widths(6)
    assert hw.shape == (len(ds), 6) and (hw >= 0).all() and (hw < 0.5).all()
    # on ink: the pixel under the waypoint, or one of its 8 neighbours (the median is ~1 px off at 32)
    img = torch.nn.functional.max_pool2d(ds.images, 3, 1, 1)[:, 0]
    col = (wp[..., 0] * 32).long().clamp(0, 31)
    row = (wp[..., 1] * 32).long().clamp(0, 31)
    on = img[torch.arange(len(ds))[:, None], row, col]
    assert on.mean() > 0.97
    # the centre waypoints, strictly on the pixel under them
    exact = ds.images[:, 0][torch.arange(len(ds))[:, None], row, col][:, 1:5]
    assert exact.mean() > 0.85
    # z follows the brush law inversion
    z = ((hw - 0.01) / 0.19).clamp(0, 1)
    assert torch.allclose(wp[..., 2], z)


def _write_stroke(path: Path, kind: str, size: int = 96) -> None:
    img = np.full((size, size), 250, np.uint8)
    if kind == "h":
        cv2.line(img, (15, 50), (80, 45), 20, 7)
    elif kind == "v":
        cv2.line(img, (48, 10), (50, 85), 20, 7)
    else:
        cv2.circle(img, (50, 50), 9, 20, -1)
    assert cv2.imwrite(str(path), img)


def test_image_folder_loads(tmp_path):
    (tmp_path / "j").mkdir()
    (tmp_path / "点").mkdir()
    for i in range(3):
        _write_stroke(tmp_path / "j" / f"h{i}.png", "h")
    for i in range(2):
        _write_stroke(tmp_path / "点" / f"d{i}.png", "d")
    ds = load_image_folder(tmp_path)
    assert ds.classes == ("j", "k") and ds.class_names == ("横", "点")
    assert ds.labels.tolist() == [0, 0, 0, 1, 1]
    assert ds.images.shape == (5, 1, 32, 32) and set(torch.unique(ds.images).tolist()) == {0.0, 1.0}
    h = ds.images[0, 0]
    assert (h.sum(1) > 0).sum() < (h.sum(0) > 0).sum()  # a horizontal stroke is wider than tall
    ordered = load_image_folder(tmp_path, classes=["k", "横"])
    assert ordered.classes == ("k", "j") and ordered.labels.tolist() == [0, 0, 1, 1, 1]
    assert all(p.parent.name == ("点" if y == 0 else "j") for p, y in zip(ordered.paths, ordered.labels.tolist()))


def test_image_folder_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="missing"):
        load_image_folder(tmp_path / "missing")
    with pytest.raises(ValueError, match="no class sub-folders"):
        load_image_folder(tmp_path)
    (tmp_path / "j").mkdir()
    with pytest.raises(ValueError, match="holds no images"):
        load_image_folder(tmp_path)
    _write_stroke(tmp_path / "j" / "ok.png", "h")
    (tmp_path / "j" / "notes.png").write_text("not an image")
    with pytest.raises(ValueError, match="notes.png"):
        load_image_folder(tmp_path)
    (tmp_path / "j" / "notes.png").unlink()
    cv2.imwrite(str(tmp_path / "j" / "blank.png"), np.full((40, 40), 255, np.uint8))
    with pytest.raises(ValueError, match="blank.png"):
        load_image_folder(tmp_path)
    (tmp_path / "j" / "blank.png").unlink()
    (tmp_path / "squiggle").mkdir()
    with pytest.raises(ValueError, match="squiggle"):
        load_image_folder(tmp_path)


@pytest.mark.skipif(not (HANZI_TGZ.is_file() and CNCHAR_TGZ.is_file()), reason=f"source tarballs not in {SHARED_DATA}")
def test_build_deterministic_and_matches_committed(tmp_path):
    """A build here gives the committed files byte for byte: the build is deterministic (the committed
    files were built on another machine, at another time) and the committed data are not stale."""
    from calligraphy.data.build import build

    a = tmp_path / "a"
    build(HANZI_TGZ, CNCHAR_TGZ, a)
    names = sorted(p.name for p in a.iterdir())
    assert names == sorted(p.name for p in DATA_DIR.iterdir())
    for name in names:
        assert (a / name).read_bytes() == (DATA_DIR / name).read_bytes(), f"committed {name} is stale"
