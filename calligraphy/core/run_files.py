"""What a run folder holds, by name, and the check that a folder is one: the lowest layer, so that
the policy loader, the evaluation and the command-line tools agree without importing training.

Files: ``config.yaml`` (the resolved config), ``checkpoint.pt``, ``policy.pt`` (the actor alone),
``eval.json``, ``written.pt``, ``summary.json``, ``status.json``, ``run.log``, ``logs/`` (metrics),
``images/`` and ``.lock``; ``calligraphy/run/folder.py`` owns the lock, the state and the rules.
"""

from __future__ import annotations

from pathlib import Path

from calligraphy.core.checkpoint import CHECKPOINT

CONFIG, EVAL, WRITTEN, SUMMARY, POLICY = "config.yaml", "eval.json", "written.pt", "summary.json", "policy.pt"
STATUS, LOG, LOCK, LOGS, IMAGES, ASIDE = "status.json", "run.log", ".lock", "logs", "images", "previous"
SCALARS = Path(LOGS) / "scalars"
STATES = ("running", "finished", "failed", "interrupted")
# what makes a folder "hold a run": any of these (a folder with other files only is still free)
RUN_FILES = (CONFIG, CHECKPOINT, POLICY, EVAL, WRITTEN, SUMMARY, STATUS, LOG, LOGS)


class RunFolderError(RuntimeError):
    """A run folder that cannot be used as asked, with a message for the user."""


# ---- what a folder holds ---------------------------------------------------------------------------
def holds_run(folder: Path) -> bool:
    folder = Path(folder)
    return folder.is_dir() and any((folder / name).exists() for name in RUN_FILES)


def check_run_folder(folder, need=(CONFIG,), what: str = "run folder") -> Path:
    """``folder`` (or its checkpoint.pt) as a run folder holding ``need``, else a RunFolderError naming what is wrong."""
    folder = Path(folder)
    if folder.is_file() and folder.name == CHECKPOINT:
        folder = folder.parent  # <run>/checkpoint.pt names the same run
    if not folder.exists():
        raise RunFolderError(f"{folder} does not exist (expected a {what} of train.py)")
    if not folder.is_dir():
        raise RunFolderError(f"{folder} is not a folder (expected a {what} of train.py)")
    for name in need:
        if not (folder / name).is_file():
            raise RunFolderError(f"{folder} holds no {name}: is it a {what} of train.py?")
    return folder


def remove_if_empty(folder, stop=None) -> None:
    """Remove ``folder`` and its parents below ``stop`` (default: the working directory) while they are
    empty: Hydra makes a run folder before train.py's main() runs, and a refused start leaves none."""
    folder, stop = Path(folder).resolve(), Path(stop or Path.cwd()).resolve()
    while folder != stop:
        try:
            folder.rmdir()  # only an empty folder goes
        except OSError:
            return
        if stop not in folder.parents:
            return
        folder = folder.parent
