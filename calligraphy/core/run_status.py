"""Who owns a run folder and what state its run is in: the lock and ``status.json``.

* the lock: a process that trains in the folder holds an exclusive ``flock`` on ``.lock`` (the kernel
  drops it when the process dies, however it dies), with its pid written inside; a second process is
  refused with that pid;
* the state in ``status.json``: ``running``, ``finished``, ``failed`` or ``interrupted``.  A
  ``running`` folder whose lock nobody holds was killed (SIGKILL, power loss): ``resume=`` continues it.

Readers (the evaluation, write.py, the report) need this and nothing of training, so it sits low.
"""

from __future__ import annotations

import errno
import fcntl
import json
import os
import time
from datetime import datetime
from pathlib import Path

from calligraphy.core.checkpoint import write_json_atomic
from calligraphy.core.run_files import LOCK, STATES, STATUS, SUMMARY, RunFolderError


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
        raise RunFolderError(
            f"{folder} is in use: process {holder} is training in it; wait for it to end or stop it, "
            "or train into another folder"
        )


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
    """finished, failed, interrupted, running, died (running, but no process holds its lock: killed,
    power loss) or unknown; a folder from before status.json existed is finished when it has its summary.json."""
    folder = Path(folder)
    status = read_status(folder)
    if status is None:
        return "finished" if (folder / SUMMARY).is_file() else "unknown"
    state = status.get("state", "unknown")
    if state == "running" and FolderLock.held(folder) is None:
        return "died"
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
    if state == "died":
        return f"run {folder} is not finished: its process died while running{at} (resume={folder} continues it)"
    if state == "running":
        return f"run {folder} is still training (process {status.get('pid')}){at}"
    if state == "unknown":
        return f"run {folder} has no recorded state ({STATUS}, {SUMMARY}): it may be unfinished"
    return f"run {folder} is not finished: {state}{at}{why}"
