"""Files read back from a run folder someone else wrote, and the caches: a pickle that would run code
(os.system) in policy.pt, written.pt or any cache file is refused unread with one line naming the file;
a cache file truncated, overwritten with garbage or of the wrong shape is said in one warning line
naming it and rebuilt.  (checkpoint.pt's case: tests/test_runs.py.)"""

import json
import logging
import os
import shutil
from dataclasses import dataclass
from pathlib import Path

import pytest
import torch
from torch import nn

from calligraphy.core.checkpoint import CHECKPOINT
from calligraphy.core.run_files import EVAL, POLICY, WRITTEN, RunFolderError
from calligraphy.core.safe_load import LoadError, RefusedFileError, load_tensors
from calligraphy.data import StrokeDataset
from calligraphy.eval.__main__ import main as eval_main
from calligraphy.eval.evaluate import cached_floor, real_features
from calligraphy.eval.stroke_features import load_or_train_stroke_features
from calligraphy.fit.cache import fitted
from calligraphy.fit.optimise import FitConfig
from calligraphy.nets.policy import load_run_policy
from calligraphy.report.figures import grid_png
from calligraphy.report.runs import Run
from calligraphy.writing.errors import WriteError
from calligraphy.writing.stroke import write_stroke


class RunsCode:
    """Unpickled, it would run ``touch marker``: what a stranger's file may hold."""

    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


def one_line(message: str) -> bool:
    return "\n" not in message.strip()


@pytest.fixture
def shared(tiny_run, tmp_path):
    """A copy of a finished run folder, as one gets it from someone else."""
    folder = tmp_path / "shared_run"
    shutil.copytree(tiny_run, folder, ignore=shutil.ignore_patterns(".lock"))
    return folder


def test_load_tensors_refuses_code_and_names_damage_in_one_line(tmp_path):
    marker = tmp_path / "PWNED"
    torch.save({"a": torch.zeros(3), "b": RunsCode(marker)}, tmp_path / "code.pt")
    with pytest.raises(RefusedFileError) as refused:
        load_tensors(tmp_path / "code.pt", what="policy")
    assert "posix.system" in str(refused.value) and one_line(str(refused.value)) and not marker.exists()
    torch.save({"a": torch.zeros(1000)}, tmp_path / "good.pt")
    (tmp_path / "cut.pt").write_bytes((tmp_path / "good.pt").read_bytes()[:500])
    (tmp_path / "junk.pt").write_bytes(b"\x80\x02garbage" * 50)
    for name in ("cut.pt", "junk.pt"):
        with pytest.raises(LoadError, match="corrupt or unreadable") as damaged:
            load_tensors(tmp_path / name)
        assert not isinstance(damaged.value, RefusedFileError) and one_line(str(damaged.value))
        assert str(tmp_path / name) in str(damaged.value)


def test_a_policy_that_would_run_code_is_refused_by_load_run_policy_and_the_writer(shared, tmp_path):
    marker = tmp_path / "PWNED"
    state = torch.load(shared / POLICY, weights_only=True)
    torch.save({**state, "classes": RunsCode(marker)}, shared / POLICY)
    with pytest.raises(RunFolderError, match="policy .*policy.pt holds more than tensors") as e:
        load_run_policy(shared)
    assert one_line(str(e.value))
    png = tmp_path / "stroke.png"
    shutil.copy(Path(__file__).parent / "data" / "procedural_strokes" / "j" / "00.png", png)
    with pytest.raises(WriteError, match="refused unread") as e:
        write_stroke(shared, png, stroke="j", out_dir=tmp_path / "out")
    assert one_line(str(e.value)) and not (tmp_path / "out").exists() and not marker.exists()


def test_written_strokes_that_would_run_code_are_refused_by_eval_and_the_report(shared, tmp_path, capsys):
    marker = tmp_path / "PWNED"
    (shared / EVAL).write_text("{}")
    torch.save({"end": {"images": torch.zeros(2, 1, 8, 8), "labels": RunsCode(marker)}}, shared / WRITTEN)
    (shared / CHECKPOINT).unlink()  # an evaluated run shared without its checkpoint
    assert eval_main([str(shared), "--add-inception"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("error: written strokes ") and "refused unread" in err and err.count("\n") == 1
    with pytest.raises(RefusedFileError):
        grid_png(Run(shared, {}, {}), tmp_path / "grid.png", ["j"])
    assert not marker.exists() and json.loads((shared / EVAL).read_text()) == {}


# ---- the caches ------------------------------------------------------------------------------------
@dataclass
class Strokes:
    """The few strokes a cache is keyed by: what dataset_settings reads."""

    images: torch.Tensor
    labels: torch.Tensor
    classes: tuple = ("j", "k")


@pytest.fixture(scope="module")
def strokes():
    ds = StrokeDataset(split="test", classes=["j", "k"], max_per_class=6)
    return Strokes(ds.images, ds.labels)


class Pixels(nn.Module):
    """A feature extractor with a cache key: 16 averages of the image."""

    cache_key = "test/pixels"

    def forward(self, x):
        return nn.functional.adaptive_avg_pool2d(x.float(), 4).flatten(1)


DAMAGE = {
    "truncated": lambda data: data[: len(data) // 3],
    "garbage": lambda data: os.urandom(len(data)),
    "runs code": None,  # a pickle naming os.system, written by the test
    "wrong shape": None,  # a valid file of other contents
}


def damage(path: Path, how: str, marker: Path, wrong) -> None:
    if how == "runs code":  # in a .json cache too: its bytes are then garbage to the JSON reader
        torch.save({"x": RunsCode(marker)}, path)
    elif how == "wrong shape":
        torch.save(wrong, path) if path.suffix == ".pt" else path.write_text(json.dumps(wrong))
    else:
        path.write_bytes(DAMAGE[how](path.read_bytes()))


def heals(path: Path, how: str, marker: Path, wrong, build, caplog) -> tuple:
    """Damage the cache file ``path`` as ``how`` says; ``build()`` then warns in one line naming it and
    writes a sound one in its place.  Returns what build gave before and after."""
    good = build()
    damage(path, how, marker, wrong)
    with caplog.at_level(logging.WARNING, logger="calligraphy.cache"):
        caplog.clear()
        again = build()
    (record,) = caplog.records
    assert str(path) in record.getMessage() and "rebuilding" in record.getMessage()
    assert one_line(record.getMessage()) and not marker.exists()
    caplog.clear()
    assert build() is not None and not caplog.records  # the rebuilt file is read back, no warning
    return good, again


@pytest.mark.parametrize("how", list(DAMAGE))
def test_the_fitted_waypoints_cache_heals(strokes, tmp_path, how, caplog):
    config = FitConfig(steps=2, press_scales=(1.0,))
    build = lambda: fitted(strokes, config=config, cache=tmp_path)  # noqa: E731
    build()
    (path,) = tmp_path.glob("fitted_*.pt")
    wrong = {"actions": torch.zeros(1, 18), "iou": torch.zeros(1), "start_iou": torch.zeros(1)}
    good, again = heals(path, how, tmp_path / "PWNED", wrong, build, caplog)
    assert torch.equal(good.actions, again.actions)


@pytest.mark.parametrize("how", list(DAMAGE))
def test_the_feature_and_floor_caches_heal(strokes, tmp_path, how, caplog):
    ex = {"stroke": Pixels()}
    build = lambda: real_features(strokes, ex, tmp_path)["stroke"]  # noqa: E731
    build()
    (path,) = tmp_path.glob("features_stroke_*.pt")
    good, again = heals(path, how, tmp_path / "PWNED", torch.zeros(1, 16), build, caplog)
    assert torch.equal(good, again)
    build = lambda: cached_floor(strokes, ex, tmp_path)  # noqa: E731
    build()
    (path,) = tmp_path.glob("floor_stroke_*.json")
    good, again = heals(path, how, tmp_path / "PWNED", {"all": "fid"}, build, caplog)
    assert good == again


@pytest.mark.parametrize("how", list(DAMAGE))
def test_the_stroke_feature_extractor_cache_heals(strokes, tmp_path, how, caplog):
    def build():
        return load_or_train_stroke_features(strokes, tmp_path, feature_dim=64, epochs=1, width=4, test_dataset=strokes)

    build()
    (path,) = tmp_path.glob("stroke_features_*.pt")
    wrong = {"config": {"n_classes": 2, "feature_dim": 64, "width": 4}, "state_dict": {"w": torch.zeros(1)}, "meta": {}}
    good, again = heals(path, how, tmp_path / "PWNED", wrong, build, caplog)
    assert not again.meta["loaded"] and build().meta["loaded"]
    assert torch.equal(good(strokes.images), again(strokes.images))  # the same recipe, seeded: the same net
