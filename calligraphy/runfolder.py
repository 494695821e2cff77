"""A run folder: its file names, its owner (a lock), its recorded state, and the rules for using it.

One module owns what a run folder is, so train.py, the evaluation, the report and write.py agree:

* files: ``config.yaml`` (the resolved config), ``checkpoint.pt``, ``policy.pt`` (the actor alone,
  ``calligraphy/policy.py``), ``eval.json``, ``written.pt``,
  ``summary.json``, ``status.json`` (the state below), ``run.log`` (one line per start, resume, end),
  ``logs/`` (metrics), ``images/``, and ``.lock``;
* the lock: a process that trains in the folder holds an exclusive ``flock`` on ``.lock`` (the kernel
  drops it when the process dies, however it dies), with its pid written inside; a second process is
  refused with that pid;
* the state in ``status.json``: ``running``, ``finished``, ``failed`` or ``interrupted``.  A
  ``running`` folder whose lock nobody holds was killed (SIGKILL, power loss): ``resume=`` continues it;
* training into a folder that holds a run is refused unless ``resume=`` names it, or
  ``overwrite=true``, which moves the old files into ``previous/<time>/`` (nothing is deleted).
"""

from __future__ import annotations

import errno
import fcntl
import json
import os
import shutil
import time
from datetime import datetime
from pathlib import Path

from .checkpoint import CHECKPOINT, CheckpointError, load_checkpoint, write_atomic, write_json_atomic

CONFIG, EVAL, WRITTEN, SUMMARY, POLICY = "config.yaml", "eval.json", "written.pt", "summary.json", "policy.pt"
STATUS, LOG, LOCK, LOGS, IMAGES, ASIDE = "status.json", "run.log", ".lock", "logs", "images", "previous"
SCALARS = Path(LOGS) / "scalars"
STATES = ("running", "finished", "failed", "interrupted")
# what makes a folder "hold a run": any of these (a folder with other files only is still free)
RUN_FILES = (CONFIG, CHECKPOINT, POLICY, EVAL, WRITTEN, SUMMARY, STATUS, LOG, LOGS)

__all__ = [
    "ASIDE", "CHECKPOINT", "CONFIG", "EVAL", "LOCK", "LOG", "POLICY", "RUN_FILES", "RunFolderError", "STATES", "STATUS", "SUMMARY",
    "WRITTEN", "FolderLock", "append_log", "check_run_folder", "holds_run", "load_config", "load_trainer", "move_aside",
    "read_status", "refuse_if_in_use", "remove_if_empty", "state_of", "status_note", "truncate_logs", "upgraded", "write_status",
]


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


def load_config(folder):
    """The run's config.yaml, or a RunFolderError saying why it cannot be read."""
    import yaml
    from omegaconf import DictConfig, OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    folder = check_run_folder(folder)
    try:
        cfg = OmegaConf.load(folder / CONFIG)
    except (OSError, yaml.YAMLError, OmegaConfBaseException, UnicodeDecodeError) as e:
        raise RunFolderError(f"{folder / CONFIG} is corrupt or unreadable ({type(e).__name__}: {str(e).splitlines()[0]})") from None
    if not isinstance(cfg, DictConfig):
        raise RunFolderError(f"{folder / CONFIG} is not a config (a YAML mapping)")
    missing = [k for k in ("data", "robot", "model", "algorithm", "seed") if k not in cfg]
    if missing:
        raise RunFolderError(f"{folder / CONFIG} lacks the key{'s' if len(missing) > 1 else ''} {', '.join(missing)}: not a config of train.py")
    return upgraded(cfg)


def default_config(algorithm: str = "paper"):
    """conf/'s defaults (config.yaml and its default groups, ``algorithm/<algorithm>.yaml``), unresolved."""
    from omegaconf import OmegaConf

    conf = Path(__file__).resolve().parents[1] / "conf"

    def group(name: str, option: str):
        raw = OmegaConf.load(conf / name / f"{option}.yaml")
        # "schema" is the typed schema (calligraphy/schema.py), not a file: an old run's config may hold keys
        # since removed, and merges as it is
        parents = [group(name, d) for d in raw.pop("defaults", []) if isinstance(d, str) and d not in ("_self_", "schema")]
        return OmegaConf.merge(*parents, raw)

    top = OmegaConf.load(conf / "config.yaml")
    for key in ("defaults", "hydra"):
        top.pop(key, None)
    parts = {"data": "default", "robot": "default", "model": "paper", "algorithm": algorithm}
    return OmegaConf.merge(top, {name: group(name, option) for name, option in parts.items()})


def upgraded(cfg):
    """A run's config with every setting added to conf/ since the run was made, at its default (the
    value the code of the run's time behaved as): one config shape for old and new run folders."""
    from omegaconf import OmegaConf

    name = cfg.algorithm.get("name", "paper")  # a run folder from before algorithm.name existed
    conf = Path(__file__).resolve().parents[1] / "conf" / "algorithm"
    defaults = default_config(name if (conf / f"{name}.yaml").exists() else "paper")
    merged = OmegaConf.merge(defaults, cfg)
    return OmegaConf.create(OmegaConf.to_container(merged, resolve=False))


# ---- the lock ----------------------------------------------------------------------------------------
class FolderLock:
    """An exclusive flock on ``<folder>/.lock`` holding the owner's pid; refused with the holder's pid."""

    def __init__(self, folder: Path):
        self.path, self.fd = Path(folder) / LOCK, None

    def acquire(self) -> FolderLock:
        # O_CREAT without O_TRUNC: a refused process changes nothing of the holder's file
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as e:
            holder = _holder_pid(fd) if e.errno in (errno.EAGAIN, errno.EACCES, errno.EWOULDBLOCK) else None
            os.close(fd)
            if holder is None and e.errno not in (errno.EAGAIN, errno.EACCES, errno.EWOULDBLOCK):
                raise RunFolderError(f"cannot lock {self.path}: {e}") from None
            raise RunFolderError(
                f"{self.path.parent} is in use: process {holder or '(pid not yet written)'} is training in it "
                f"(it holds {self.path}); wait for it to end or stop it, or train into another folder"
            ) from None
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        os.fsync(fd)
        self.fd = fd
        return self

    def release(self) -> None:
        if self.fd is not None:
            fcntl.flock(self.fd, fcntl.LOCK_UN)
            os.close(self.fd)
            self.fd = None

    @staticmethod
    def held(folder: Path) -> int | None:
        """The pid holding the folder's lock, or None when nobody does (no lock taken here)."""
        path = Path(folder) / LOCK
        if not path.is_file():
            return None
        fd = os.open(path, os.O_RDONLY)
        try:
            try:
                fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
            except OSError:
                return _holder_pid(fd) or -1
            fcntl.flock(fd, fcntl.LOCK_UN)
            return None
        finally:
            os.close(fd)


def refuse_if_in_use(folder) -> None:
    """A RunFolderError naming the process that trains in ``folder``, if one does."""
    holder = FolderLock.held(folder) if Path(folder).is_dir() else None
    if holder is not None:
        raise RunFolderError(f"{folder} is in use: process {holder} is training in it; wait for it to end or stop it, "
                             "or train into another folder")


def _holder_pid(fd: int) -> int | None:
    for _ in range(40):  # the holder writes its pid just after taking the lock
        os.lseek(fd, 0, os.SEEK_SET)
        text = os.read(fd, 64).decode(errors="ignore").strip()
        if text.isdigit():
            return int(text)
        time.sleep(0.05)
    return None


# ---- the recorded state ------------------------------------------------------------------------------
def read_status(folder) -> dict | None:
    path = Path(folder) / STATUS
    if not path.is_file():
        return None
    try:
        status = json.loads(path.read_text())
    except (OSError, ValueError):
        return {"state": "unknown"}
    return status if isinstance(status, dict) else {"state": "unknown"}


def write_status(folder, state: str, **info) -> None:
    assert state in STATES, state
    stamp = datetime.now().isoformat(timespec="seconds")
    write_json_atomic(Path(folder) / STATUS, {"state": state, "pid": os.getpid(), "updated": stamp, **info})


def state_of(folder) -> str:
    """finished, failed, interrupted, running, killed (running, but no process holds its lock) or
    unknown; a folder from before status.json existed is finished when it has its summary.json."""
    folder = Path(folder)
    status = read_status(folder)
    if status is None:
        return "finished" if (folder / SUMMARY).is_file() else "unknown"
    state = status.get("state", "unknown")
    if state == "running" and FolderLock.held(folder) is None:
        return "killed"
    return state


def status_note(folder) -> str | None:
    """One line on a run that is not finished (what eval, report and write.py state), else None."""
    folder = Path(folder)
    state = state_of(folder)
    if state == "finished":
        return None
    status = read_status(folder) or {}
    where = status.get("where")
    at = f" at {where}" if where else ""
    why = f": {status['reason']}" if status.get("reason") else ""
    if state == "killed":
        return f"run {folder} is not finished: it was killed while running{at} (resume={folder} continues it)"
    if state == "running":
        return f"run {folder} is still training (process {status.get('pid')}){at}"
    if state == "unknown":
        return f"run {folder} has no recorded state ({STATUS}, {SUMMARY}): it may be unfinished"
    return f"run {folder} is not finished: {state}{at}{why}"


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
            write_atomic(csv, lambda f, text="".join(keep).encode(): f.write(text))
    return dropped


def _after(line: str, step: int) -> bool:
    try:
        return int(float(line.split(",", 1)[0])) > step
    except ValueError:
        return False  # a header or a foreign line: kept


# ---- loading a run -----------------------------------------------------------------------------------
def load_trainer(folder, device: str = "cpu", cfg=None):
    """The Trainer of a run folder, its checkpoint loaded; a RunFolderError naming anything wrong."""
    from .factory import make_device
    from .methods import make_trainer
    from .trainer import data_fingerprint, fingerprint, structure_of

    folder = check_run_folder(folder, need=(CONFIG, CHECKPOINT))
    cfg = cfg if cfg is not None else load_config(folder)
    cfg.device = device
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
        trainer = make_trainer(cfg, folder)
    except (ValueError, KeyError, FileNotFoundError) as e:
        raise RunFolderError(f"cannot rebuild the run of {folder} from its {CONFIG}: {e}") from None
    stored = state.get("data_fingerprint")
    if stored is not None and stored != data_fingerprint(trainer.train_ds):
        raise RunFolderError(
            f"the training data of {folder} differ from those its checkpoint was trained on (data fingerprint "
            f"{data_fingerprint(trainer.train_ds)}, checkpoint {stored}): data.folder or the data set changed"
        )
    try:
        trainer.load_state_dict(state)
    except (KeyError, RuntimeError, ValueError, TypeError) as e:
        raise RunFolderError(f"checkpoint {folder / CHECKPOINT} is incomplete or from another version ({type(e).__name__}: {e})") from None
    return trainer
