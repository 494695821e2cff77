"""Evaluate a run folder: FID/KID of what the trained actor writes, the floor, and fidelity.

``evaluate_run`` writes ``eval.json`` (and ``written.pt``, the written strokes, so a slower metric
such as the Inception FID can be added later without the GPU that trained the run).  "start" is the
same measurement with the actor as it was before the first actor-critic update (after GAN
pre-training), so every run reports how far it moved.
"""

from __future__ import annotations

import copy
import json
from pathlib import Path

import torch

from calligraphy.config.run_config import load_config
from calligraphy.config.values import make_writer_config
from calligraphy.core.cache import cache_dir
from calligraphy.core.checkpoint import CHECKPOINT, save_atomic, write_json_atomic
from calligraphy.core.run_files import EVAL, WRITTEN, RunFolderError, check_run_folder
from calligraphy.core.run_status import FolderLock
from calligraphy.core.safe_load import LoadError, load_tensors
from calligraphy.data.from_config import make_dataset
from calligraphy.eval.evaluate import cached_floor, evaluate_images, make_extractors
from calligraphy.eval.fidelity import fidelity, fidelity_from_actions, oracle_fidelity
from calligraphy.eval.inception import InceptionFeatures
from calligraphy.fit.cache import fitted_waypoints
from calligraphy.run.folder import load_run


def _not_in_use(run_dir: Path) -> None:
    holder = FolderLock.held(run_dir)
    if holder is not None:
        raise RunFolderError(f"{run_dir} is in use: process {holder} is training in it; evaluate it when that run ends")


def trained(progress) -> dict:
    """How far the evaluated actor was trained: eval.json says it, so a half-finished run's "end" is not
    mistaken for a trained one's (phase "done": training finished)."""
    return {
        "phase": progress.phase,
        "gan_iterations": progress.gan_iteration,
        "ac_iterations": progress.ac_iteration,
        "stopped_by": progress.stopped_by,
    }


@torch.no_grad()
def written_strokes(trainer, actor, per_class: int, seed: int = 1234):
    """The actor writing ``per_class`` strokes of each class from the method's own states."""
    gen = torch.Generator().manual_seed(seed)
    labels = torch.arange(trainer.n_classes).repeat_interleave(per_class)
    images = []
    for chunk in labels.split(1024):
        chunk = chunk.to(trainer.device)
        state = trainer.sampler.states_for(chunk, generator=gen)
        images.append(trainer.write(actor(state, chunk)).cpu())
    return torch.cat(images), labels


def _actors(trainer, actor_at_start: dict | None):
    end = trainer.nets["actor"]
    actors = {"end": end}
    if actor_at_start is not None:
        start = copy.deepcopy(end)  # its own copy of the shared trunk, so the run's actor is untouched
        start.load_state_dict(actor_at_start)
        actors["start"] = start
    return actors


def _evaluated_run(run_dir: Path):
    """(eval.json, written.pt, the training set) of an evaluated run folder; no checkpoint needed."""

    run_dir = check_run_folder(run_dir)
    for need in (EVAL, WRITTEN):
        if not (run_dir / need).is_file():
            raise RunFolderError(f"{run_dir} holds no {need}: evaluate the run from its checkpoint first")
    _not_in_use(run_dir)
    cfg = load_config(run_dir)
    try:
        out = json.loads((run_dir / EVAL).read_text())
    except (OSError, ValueError) as e:
        raise RunFolderError(f"{run_dir / EVAL} is corrupt ({type(e).__name__}: {e})") from None
    try:
        written = load_tensors(run_dir / WRITTEN, what="written strokes")
    except LoadError as e:
        raise RunFolderError(str(e)) from None
    return out, written, make_dataset(cfg.data, "train")


def rescore_written(run_dir: str | Path, inception: bool = True, device: str = "cpu") -> dict:
    """Recompute the image metrics of ``eval.json`` from ``written.pt`` alone (no checkpoint needed),
    e.g. to add the Inception FID on a CPU machine to a run trained on a GPU."""
    run_dir = Path(run_dir)
    out, written, train_ds = _evaluated_run(run_dir)
    extractors = {k: v.to(device) for k, v in make_extractors(train_ds, cache_dir(), inception=inception).items()}
    out["floor"] = cached_floor(train_ds, extractors, cache_dir())
    for name, w in written.items():
        out[name] = evaluate_images(train_ds, w["images"].float(), w["labels"], extractors, cache_dir=cache_dir())
    out["extractors"] = sorted(extractors)
    out["fid_stroke"] = out["end"]["all"]["fid_stroke"]
    write_json_atomic(run_dir / EVAL, out)
    return out


def add_inception(run_dir: str | Path, device: str = "cpu", parts: tuple[str, ...] | None = None) -> dict:
    """Add the Inception-v3 FID/KID to ``eval.json`` from ``written.pt``, leaving every other number
    as it was: a run evaluated on a CPU (where Inception is slow) gets its Inception column on a GPU,
    or the reverse, without its stroke-feature numbers moving by a float's rounding.  ``parts``: only
    these of written.pt's actors (e.g. ``("end",)``, the trained one: half the Inception passes)."""

    run_dir = Path(run_dir)
    out, written, train_ds = _evaluated_run(run_dir)
    unknown = sorted(set(parts or ()) - set(written))
    if unknown:
        raise ValueError(f"--parts: {run_dir / WRITTEN} holds {sorted(written)}, not {unknown}")
    extractors = {"inception": InceptionFeatures().to(device)}
    rows_of = {"floor": cached_floor(train_ds, extractors, cache_dir())}
    for name, w in written.items():
        if parts is None or name in parts:
            rows_of[name] = evaluate_images(
                train_ds, w["images"].float(), w["labels"], extractors, cache_dir=cache_dir()
            )
    for part, rows in rows_of.items():
        for cls, values in rows.items():
            out.setdefault(part, {}).setdefault(cls, {}).update({k: v for k, v in values.items() if "inception" in k})
    out["extractors"] = sorted(set(out.get("extractors", [])) | {"inception"})
    write_json_atomic(run_dir / EVAL, out)
    return out


def evaluate_run(
    run_dir: str | Path,
    trained_run=None,
    inception: bool = False,
    device: str = "cpu",
    per_class: int | None = None,
) -> dict:
    """Evaluate ``trained_run`` (learner, progress), or the run folder's checkpoint (or its written.pt)."""
    run_dir = Path(run_dir)
    if trained_run is None:
        run_dir = check_run_folder(run_dir)
        if not (run_dir / CHECKPOINT).is_file() and (run_dir / WRITTEN).is_file():
            return rescore_written(run_dir, inception, device)
        _not_in_use(run_dir)
        trained_run = load_run(run_dir, device)
    trainer, progress = trained_run
    per_class = per_class or int(trainer.cfg.eval.samples_per_class)

    train_ds, test_ds = trainer.train_ds, make_dataset(trainer.cfg.data, "test")
    # the feature nets run where the run does (Inception over ~10k images is minutes on a CPU)
    extractors = {
        k: v.to(trainer.device) for k, v in make_extractors(train_ds, cache_dir(), inception=inception).items()
    }
    writer_cfg = make_writer_config(trainer.cfg.robot)
    out = {
        "run_dir": str(run_dir),
        "trained": trained(progress),
        "samples_per_class": per_class,
        "extractors": sorted(extractors),
    }
    out["floor"] = cached_floor(train_ds, extractors, cache_dir())
    written = {}
    for name, actor in _actors(trainer, progress.actor_at_start).items():
        actor.eval()
        images, labels = written_strokes(trainer, actor, per_class)
        written[name] = {"images": images.to(torch.uint8), "labels": labels}
        out[name] = evaluate_images(train_ds, images, labels, extractors, cache_dir=cache_dir())
        if test_ds is not None:
            out[f"fidelity_{name}"] = fidelity(
                lambda x, y, a=actor: a(x.to(trainer.device), y.to(trainer.device)),
                test_ds,
                writer_cfg,
                str(trainer.device),
            )
    if test_ds is not None:
        out["fidelity_oracle"] = oracle_fidelity(test_ds, writer_cfg, str(trainer.device))
        # .get: the run folders of earlier versions have no eval.fit (re-evaluated, they stay without the row)
        if trainer.cfg.eval.fit and writer_cfg.path == "fast":
            fitted = fitted_waypoints(test_ds, writer_cfg, device=trainer.device).reshape(len(test_ds), -1)
            out["fidelity_fit"] = fidelity_from_actions(fitted, test_ds, writer_cfg, str(trainer.device))
        out["fidelity_iou"] = out["fidelity_end"]["all"]["iou"]
    out["fid_stroke"] = out["end"]["all"]["fid_stroke"]
    save_atomic(written, run_dir / WRITTEN)
    write_json_atomic(run_dir / EVAL, out)
    return out
