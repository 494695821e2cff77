"""The run folders below a folder, each with its state, progress and age: where a user looks first.

A run is ``running`` while its process holds the folder's lock and ``died`` where status.json says
running but no process holds it (SIGKILL, power loss: ``resume=`` continues it); ``age`` is the time
since status.json was last written, the heartbeat of a running one (``run.status_every_s``).
"""

from __future__ import annotations

from datetime import datetime
from pathlib import Path

from calligraphy.core.run_files import CONFIG, STATUS
from calligraphy.core.run_status import read_status, state_of

SKIP = {".git", ".venv", "node_modules", "__pycache__", "previous"}  # never run folders, or old runs moved aside


def run_folders(root: Path) -> list[Path]:
    """Every folder at or below ``root`` that holds a run (its config.yaml or status.json)."""
    root = Path(root)
    found = []
    for folder in [root, *sorted(p for p in root.rglob("*") if p.is_dir() and not SKIP & set(p.parts))]:
        if (folder / CONFIG).is_file() or (folder / STATUS).is_file():
            found.append(folder)
    return found


def describe_run(folder: Path, now: datetime | None = None) -> dict:
    """One run's row: its state, where it is, its progress and the age of its status."""
    status = read_status(folder) or {}
    now = now or datetime.now()
    try:
        age = (now - datetime.fromisoformat(status["updated"])).total_seconds()
    except (KeyError, TypeError, ValueError):
        age = None
    step, planned = status.get("step"), status.get("planned_steps")
    return {
        "folder": str(folder),
        "state": state_of(folder),
        "where": status.get("where"),
        "progress": round(step / planned, 4) if isinstance(step, int) and planned else None,
        "left_s_at_most": status.get("left_s_at_most"),
        "age_s": None if age is None else round(age, 1),
        "pid": status.get("pid"),
    }


def list_runs(roots) -> list[dict]:
    return [describe_run(folder) for root in roots for folder in run_folders(root)]
