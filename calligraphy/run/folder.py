"""A run folder: its file names, its owner (a lock), its recorded state, and the rules for using it.

The file names are ``calligraphy/core/run_files.py``'s, the lock and the state
``calligraphy/core/run_status.py``'s; this module holds what training does with a folder: its log,
moving an old run aside, cutting the logs back to a resumed checkpoint, and the trainer of a folder.
Training into a folder that holds a run is refused unless ``resume=`` names it, or
  ``overwrite=true``, which moves the old files into ``previous/<time>/`` (nothing is deleted).
"""

from __future__ import annotations

import os
import shutil
from datetime import datetime
from pathlib import Path

from omegaconf import OmegaConf

from calligraphy.config.run_config import load_config
from calligraphy.config.structure import structure_of
from calligraphy.config.values import make_device
from calligraphy.core.checkpoint import CHECKPOINT, CheckpointError, fingerprint, load_checkpoint, write_atomic
from calligraphy.core.run_files import (
    ASIDE,
    CONFIG,
    LOCK,
    LOG,
    SCALARS,
    RunFolderError,
    check_run_folder,
)
from calligraphy.learners.paper import data_fingerprint
from calligraphy.learners.registry import make_trainer
from calligraphy.run.state import restore


def append_log(folder, line: str) -> None:
    """One line of the run's history in run.log (start, resume with its changed keys, end)."""
    stamp = datetime.now().isoformat(timespec="seconds")
    with open(Path(folder) / LOG, "a", encoding="utf-8") as f:
        f.write(f"{stamp} pid {os.getpid()}: {line}\n")


# ---- overwrite ---------------------------------------------------------------------------------------
def move_aside(folder) -> Path:
    """Move everything of the old run (all but the lock and earlier moved-aside runs) into previous/<time>/."""
    folder = Path(folder)
    stamp = datetime.now().strftime("%Y-%m-%d_%H-%M-%S")
    dest, n = folder / ASIDE / stamp, 1
    while dest.exists():
        n += 1
        dest = folder / ASIDE / f"{stamp}_{n}"
    dest.mkdir(parents=True)
    for entry in sorted(folder.iterdir()):
        if entry.name not in (LOCK, ASIDE):
            shutil.move(str(entry), str(dest / entry.name))
    return dest


# ---- metric logs -------------------------------------------------------------------------------------
def truncate_logs(folder, step: int) -> int:
    """Drop the CSV metric rows logged after ``step`` (a checkpoint's), so a resumed run logs no step
    twice; returns how many rows went.  TensorBoard and wandb logs are not truncated."""
    scalars, dropped = Path(folder) / SCALARS, 0
    if not scalars.is_dir():
        return 0
    for csv in sorted(scalars.rglob("*.csv")):
        lines = csv.read_text().splitlines(keepends=True)
        keep = [line for line in lines if not _after(line, step)]
        if len(keep) != len(lines):
            dropped += len(lines) - len(keep)
            text = "".join(keep).encode()
            write_atomic(csv, lambda f, text=text: f.write(text))
    return dropped


def _after(line: str, step: int) -> bool:
    try:
        return int(float(line.split(",", 1)[0])) > step
    except ValueError:
        return False  # a header or a foreign line: kept


# ---- loading a run -----------------------------------------------------------------------------------
def load_trainer(folder, device: str = "cpu", cfg=None):
    """The learner of a run folder, its checkpoint loaded; a RunFolderError naming anything wrong."""
    return load_run(folder, device, cfg)[0]


def load_run(folder, device: str = "cpu", cfg=None):
    """(the learner, its progress) of a run folder, its checkpoint loaded; a RunFolderError naming anything wrong."""

    folder = check_run_folder(folder, need=(CONFIG, CHECKPOINT))
    cfg = OmegaConf.merge(cfg if cfg is not None else load_config(folder), {"device": device})
    try:
        make_device(device)
    except (ValueError, RuntimeError) as e:
        raise RunFolderError(f"device: {e}") from None
    try:
        state = load_checkpoint(folder / CHECKPOINT, expect_fingerprint=fingerprint(structure_of(cfg)))
    except CheckpointError as e:
        raise RunFolderError(str(e)) from None
    except (KeyError, TypeError) as e:
        raise RunFolderError(f"{folder / CONFIG} lacks a setting the run needs ({e})") from None
    try:
        trainer = make_trainer(cfg)
    except (ValueError, KeyError, FileNotFoundError) as e:
        raise RunFolderError(f"cannot rebuild the run of {folder} from its {CONFIG}: {e}") from None
    stored = state.get("data_fingerprint")
    if stored is not None and stored != data_fingerprint(trainer.train_ds):
        raise RunFolderError(
            f"the training data of {folder} differ from those its checkpoint was trained on (data fingerprint "
            f"{data_fingerprint(trainer.train_ds)}, checkpoint {stored}): data.folder or the data set changed"
        )
    try:
        progress = restore(trainer, state)
    except (KeyError, RuntimeError, ValueError, TypeError) as e:
        raise RunFolderError(
            f"checkpoint {folder / CHECKPOINT} is incomplete or from another version ({type(e).__name__}: {e})"
        ) from None
    return trainer, progress
