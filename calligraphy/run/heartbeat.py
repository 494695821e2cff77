"""status.json while a run trains: where it is, how long it has run, at most how long it has left and
its last metrics, rewritten atomically at a log point at most every ``run.status_every_s`` seconds.
Its ``updated`` time is the heartbeat: a reader tells a run that trains from one that died by it and by
the folder's lock (calligraphy/core/run_status.py)."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path

from calligraphy.core.run_status import write_status
from calligraphy.learners.progress import RunProgress

SHOWN = ("train/loss_actor", "train/loss_critic", "train/loss_discriminator", "train/loss_generator", "train/reward")


@dataclass
class Heartbeat:
    """Called at every log point with the progress and its metrics; writes status.json when due."""

    run_dir: Path
    resumes: list
    planned_steps: int  # GAN iterations + the actor-critic's cap: the stop rule may end the run sooner
    every_s: float = 5.0
    clock: object = time.monotonic
    started: float = field(default=math.nan)
    first_step: int = 0
    last_beat: float = -math.inf

    def __call__(self, progress: RunProgress, metrics: dict) -> None:
        now = self.clock()
        if math.isnan(self.started):  # the first log point of this process (a resumed run starts mid-way)
            self.started, self.first_step = now, progress.step
        if now - self.last_beat < self.every_s:
            return
        self.last_beat = now
        elapsed, done = now - self.started, progress.step - self.first_step
        left = (self.planned_steps - progress.step) * elapsed / done if done > 0 else None
        write_status(
            self.run_dir,
            "running",
            where=progress.where(),
            step=progress.step,
            planned_steps=self.planned_steps,
            elapsed_s=round(elapsed, 1),
            left_s_at_most=None if left is None else round(max(left, 0.0), 1),
            metrics={k.split("/")[-1]: round(float(metrics[k]), 6) for k in SHOWN if k in metrics},
            resumes=self.resumes,
        )
