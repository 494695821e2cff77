"""Finding run folders (config.yaml + eval.json) under the folders given, and reading what they hold."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path

from omegaconf import OmegaConf

__all__ = ["Run", "ReportError", "find_runs", "load_run", "read_scalars"]

from calligraphy.core.run_files import ASIDE, CONFIG, EVAL, SCALARS, SUMMARY, WRITTEN
from calligraphy.core.run_status import state_of


class ReportError(RuntimeError):
    """Input the report cannot be built from, with a message naming it."""


@dataclass
class Run:
    path: Path
    config: dict
    eval: dict
    summary: dict = field(default_factory=dict)

    @property
    def method(self) -> str:
        """The experiment, and the learner where it is not the paper's (conf/learner/): "paper+stable_adversarial"."""
        name, recipe = str(self.config.get("experiment", "unnamed")), self.config.get("recipe", "paper")
        return name if recipe in (None, "paper") else f"{name}+{recipe}"

    @property
    def seed(self):
        return self.config.get("seed")

    @property
    def classes(self) -> list[str]:
        """Class codes in the order the run's labels index them (eval.json's order, "all" left out)."""
        end = self.eval.get("end") or self.eval.get("floor") or {}
        return [c for c in end if c != "all"]

    @property
    def state(self) -> str:
        """finished, or how far from it: the folder's recorded state, and eval.json's "trained" (an
        evaluation of a half-trained actor is not a finished run's)."""
        state = state_of(self.path)
        phase = (self.eval.get("trained") or {}).get("phase", "done")
        return state if phase == "done" or state != "finished" else f"evaluated at {phase}"

    @property
    def written(self) -> Path | None:
        p = self.path / WRITTEN
        return p if p.is_file() else None

    @property
    def scalars_dir(self) -> Path | None:
        p = self.path / SCALARS
        return p if p.is_dir() else None


def _is_run(folder: Path) -> bool:
    return (folder / CONFIG).is_file() and (folder / EVAL).is_file()


def find_runs(folders) -> tuple[list[Path], list[Path]]:
    """(run folders, folders with a config.yaml but no eval.json) under each of ``folders``, searched
    recursively; a run folder is not searched further.  A folder without any run is an error, so a
    typo in one of several folders does not silently shrink the report."""
    runs, unevaluated, seen = [], [], set()
    for top in map(Path, folders):
        if not top.is_dir():
            raise ReportError(f"{top} is not a folder")
        found = 0
        for here, dirs, files in os.walk(top):
            here_p = Path(here)
            dirs.sort()
            # .hydra holds a config.yaml of its own; previous/ the runs overwrite=true moved aside
            dirs[:] = [d for d in dirs if not d.startswith(".") and d != ASIDE]
            if CONFIG in files and EVAL in files:
                dirs[:] = []
                found += 1
                key = here_p.resolve()
                if key not in seen:  # overlapping folders (a sweep and one of its runs) count a run once
                    seen.add(key)
                    runs.append(here_p)
            elif CONFIG in files:
                unevaluated.append(here_p)
        if not found:
            hint = (
                f" ({len(unevaluated)} folders have a config.yaml but no eval.json: evaluate them with python -m calligraphy.eval RUN)"
                if unevaluated
                else ""
            )
            raise ReportError(f"no run folders (holding {CONFIG} and {EVAL}) under {top}{hint}")
    return runs, unevaluated


def load_run(folder: Path) -> Run:
    try:
        config = OmegaConf.to_container(OmegaConf.load(folder / CONFIG), resolve=True)
        eval_ = json.loads((folder / EVAL).read_text())
    except Exception as e:  # a half-written or foreign file: say which
        raise ReportError(f"{folder}: cannot read {CONFIG} / {EVAL}: {e}") from None
    summary = {}
    if (folder / SUMMARY).is_file():
        try:
            summary = json.loads((folder / SUMMARY).read_text())
        except ValueError:
            summary = {}  # the header just shows "–" for its wall time
    return Run(folder, config, eval_, summary)


def read_scalars(run: Run, name: str) -> dict[int, float] | None:
    """step -> value of torchrl CSVLogger's ``logs/scalars/<name>.csv`` (rows "step,value", no
    header); None when the run has no such file.  A resume drops the rows after its checkpoint's step
    before it logs again (runfolder.truncate_logs); were a step there twice, the later row would win."""
    d = run.scalars_dir
    if d is None or not (d / f"{name}.csv").is_file():
        return None
    out = {}
    for line in (d / f"{name}.csv").read_text().splitlines():
        parts = line.strip().split(",")
        if len(parts) != 2:
            continue
        try:
            out[int(float(parts[0]))] = float(parts[1])
        except ValueError:
            continue
    return out
