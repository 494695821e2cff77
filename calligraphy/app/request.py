"""One write asked for on the page, done as write.py does it: write.py's config (conf/write.yaml,
composed once by Hydra) with the page's inputs set on a copy, write.py's refusal, then
``calligraphy.writing.from_config.write``; into a fresh out folder of its own, so that requests
running side by side never share a file; in a worker process killed at the page's time limit
(``calligraphy.app.worker``).  Nothing here knows of gradio."""

from __future__ import annotations

import copy
import os
import shutil
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

from omegaconf import DictConfig

from calligraphy.app import worker
from calligraphy.app.settings import BUILT_IN, DEFAULT_TIME_LIMIT_S, PAGE_KEYS, TIME_LIMIT_FLAG, check_time_limit
from calligraphy.writing.errors import WriteError
from calligraphy.writing.from_config import warning_line, write
from calligraphy.writing.outputs import ANIMATION, PREVIEW
from calligraphy.writing.refusal import refusal

__all__ = ["KEEP_S", "Outcome", "Requests"]

KEEP_S = 3600.0  # a request's folder outlives it by an hour: its files stay downloadable, then go


@dataclass
class Outcome:
    """What one request gives the page: the one error line, or the write's summaries and files."""

    error: str | None = None
    method: str | None = None  # the stroke method that wrote it
    warning: str | None = None
    results: list[dict] = field(default_factory=list)
    files: list[Path] = field(default_factory=list)  # every file the write wrote, named for download

    def named(self, name: str) -> list[Path]:
        """Each written folder's file called ``name`` (preview.png, writing.gif), in order."""
        return [Path(r["out_dir"]) / name for r in self.results if (Path(r["out_dir"]) / name).is_file()]

    @property
    def previews(self) -> list[Path]:
        return self.named(PREVIEW)

    @property
    def animations(self) -> list[Path]:
        return self.named(ANIMATION)


class Requests:
    """The page's writes: ``base`` is write.py's composed config, ``root`` the folder every request's own
    folder goes in, ``time_limit_s`` the wall time each may take."""

    def __init__(self, base: DictConfig, root: Path, time_limit_s: float = DEFAULT_TIME_LIMIT_S):
        self.base, self.root = base, Path(root)
        self.time_limit_s = check_time_limit(time_limit_s)
        # the command line has started it already; for any other caller its imports run from here, not
        # in the first request's time
        worker.start_server()

    def config(self, out: Path, **values) -> DictConfig:
        """A copy of the base config with the page's values (PAGE_KEYS; None leaves a key as write.yaml has it)."""
        unknown = set(values) - set(PAGE_KEYS)
        if unknown:
            raise KeyError(f"not a key the page sets: {sorted(unknown)}")
        cfg = copy.deepcopy(self.base)
        for key, value in values.items():
            if value is not None:  # str(): a str subclass (gradio's file paths) is no value OmegaConf holds
                cfg[key] = str(value) if isinstance(value, str) else value
        cfg.out = str(out)
        return cfg

    def write(self, writer: str | None = None, **values) -> Outcome:
        """Write what ``values`` ask (write.yaml's keys) with ``writer`` (BUILT_IN or None: no checkpoint;
        else a run folder), in a folder of its own; a refusal, or a write stopped, leaves no folder."""
        self.prune()
        folder = Path(tempfile.mkdtemp(prefix="write-", dir=self.root))
        checkpoint = None if writer in (None, "", BUILT_IN) else writer
        cfg = self.config(folder / "out", checkpoint=checkpoint, **values)
        problem = refusal(cfg)
        if problem is None:
            try:
                result = worker.call(self.time_limit_s, write, cfg)
            except WriteError as e:
                problem = str(e)
            except worker.TimeLimitExceeded:
                problem = f"the write took longer than the page's limit of {self.time_limit_s:g} s ({TIME_LIMIT_FLAG})"
            except worker.WorkerDied as e:
                problem = f"the write stopped: {e}"
            else:
                return self.written(cfg, result, folder)
        # what a write stopped part way had written is no request's: its folder goes with the error line
        shutil.rmtree(folder, ignore_errors=True)
        return Outcome(error=f"error: {problem}")

    @staticmethod
    def written(cfg: DictConfig, result: list[dict] | dict, folder: Path) -> Outcome:
        """The outcome of a write that ended: its summaries, the run's warning, its files named for download."""
        results = result if isinstance(result, list) else [result]
        files = download_names(folder / "out")
        return Outcome(method=cfg.method, warning=warning_line(result), results=results, files=files)

    def prune(self) -> None:
        """Remove the request folders older than KEEP_S: a page left running does not fill the disk."""
        now = time.time()
        for old in self.root.glob("write-*"):
            try:
                if now - old.stat().st_mtime > KEEP_S:
                    shutil.rmtree(old, ignore_errors=True)
            except FileNotFoundError:  # another request pruned it first
                pass


def download_names(out: Path) -> list[Path]:
    """Every file under ``out``, each under a name that says where it came from: the file itself where
    its name is already unique (a stroke, a character), else a link named ``01_永_joints.csv`` (a text)."""
    files = sorted(p for p in out.rglob("*") if p.is_file())
    if len({p.name for p in files}) == len(files):
        return files
    named = out.parent / "downloads"
    named.mkdir(exist_ok=True)
    links = []
    for p in files:
        link = named / "_".join(p.relative_to(out).parts)
        os.link(p, link)  # the same file under a second name: no copy
        links.append(link)
    return links
