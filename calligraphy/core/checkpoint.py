"""Checkpoints written atomically, read with errors that say what is wrong.

A checkpoint is written to a temporary file in the same folder, flushed to disk, then renamed over
the old one: a run killed at any moment leaves either the old or the new checkpoint, never half.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
import threading
from pathlib import Path

from calligraphy.core.safe_load import LoadError, load_tensors

CHECKPOINT = "checkpoint.pt"
_UMASK_LOCK = threading.Lock()


class CheckpointError(RuntimeError):
    """A checkpoint that cannot be used: missing, corrupt, or from another model."""


def fingerprint(structure: dict) -> str:
    """Hash of the settings a checkpoint's tensors depend on (network shapes, classes, action size)."""
    return hashlib.sha256(json.dumps(structure, sort_keys=True, default=str).encode()).hexdigest()[:16]


def current_umask() -> int:
    """The process's umask, read without changing it: os.umask(0) and back would, for that moment, give
    every file another thread creates (a page serving several writes at once) the mode 0666."""
    try:
        with open("/proc/self/status") as f:  # Linux: the Umask line, since 4.7
            for line in f:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except OSError:
        pass
    with _UMASK_LOCK:  # elsewhere the only way to read it is to set it and set it straight back
        umask = os.umask(0o077)  # the safe side for the moment it is set
        os.umask(umask)
    return umask


def new_file_mode() -> int:
    """The permission bits open() gives a new file under the process's umask (mkstemp gives 0600)."""
    return 0o666 & ~current_umask()


def write_atomic(path: str | Path, write) -> Path:
    """Write through ``write(binary_file)`` to a temporary file beside ``path``, fsync, rename over it;
    the file keeps its mode, or a new one gets the umask's as any other file here (not mkstemp's 0600)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    mode = path.stat().st_mode & 0o777 if path.exists() else new_file_mode()
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
    try:
        os.fchmod(fd, mode)
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def save_atomic(obj, path: str | Path) -> Path:
    """``torch.save`` that leaves either the old file or the new one, never half of one."""
    import torch  # noqa: PLC0415 (torch: 2 s; the run folder's checks, core/run_status.py, answer before it loads)

    return write_atomic(path, lambda f: torch.save(obj, f))


def write_json_atomic(path: str | Path, obj) -> Path:
    text = json.dumps(obj, indent=1, ensure_ascii=False).encode()
    return write_atomic(path, lambda f: f.write(text))


def load_checkpoint(path: str | Path, expect_fingerprint: str | None = None, map_location="cpu") -> dict:
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"no checkpoint at {path}")
    try:
        state = load_tensors(path, map_location, what="checkpoint")
    except LoadError as e:
        raise CheckpointError(str(e)) from None
    if not isinstance(state, dict) or "fingerprint" not in state or "models" not in state:
        raise CheckpointError(f"{path} is not a calligraphy-robot checkpoint")
    if expect_fingerprint is not None and state["fingerprint"] != expect_fingerprint:
        raise CheckpointError(
            f"checkpoint {path} belongs to another model (fingerprint {state['fingerprint']}, this config "
            f"needs {expect_fingerprint}): its networks, classes or action size differ from the config's"
        )
    return state
