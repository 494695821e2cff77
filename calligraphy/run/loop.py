"""The loop of Algorithm 1: GAN pre-training, then the actor-critic until the stop rule, for any learner.

It owns the run's progress (calligraphy/learners/progress.py) and the schedule (the phase change, the
iteration cap, the terminal threshold of Eq. 8-10 through ``learner.ac_iteration_step``'s answer), the
metric rows and the logger, the image grids, the checkpoints on their schedule and the stop a signal
asks for; a learner (``calligraphy/learners/paper.py`` and its subclasses) makes one iteration of each
phase and keeps its own state (calligraphy/run/state.py saves both).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import torch
from tqdm.auto import tqdm

from calligraphy.core.checkpoint import CHECKPOINT
from calligraphy.core.images import grid_image, write_png
from calligraphy.learners.progress import NonFiniteLossError, RunProgress
from calligraphy.run.state import save


class TrainingInterrupted(Exception):
    """SIGINT/SIGTERM asked the run to stop: it stopped at an iteration boundary, its checkpoint saved."""


SHOWN = {"train/loss_discriminator", "train/loss_generator", "train/loss_actor", "train/loss_critic", "train/reward"}


@dataclass
class Run:
    """What the loop works with: the learner, its progress, the run folder, the logger, the stop asked."""

    learner: object
    progress: RunProgress
    run_dir: Path
    logger: object = None
    stop_requested: Callable[[], bool] = field(default=lambda: False)
    on_log: Callable[[RunProgress, dict], None] | None = None  # at every log point (status.json's heartbeat)

    def save(self) -> Path:
        return save(self.learner, self.progress, self.run_dir)


def run(
    learner,
    progress: RunProgress,
    run_dir,
    *,
    logger=None,
    stop_requested: Callable[[], bool] | None = None,
    show_progress: bool = True,
    on_log: Callable[[RunProgress, dict], None] | None = None,
) -> dict:
    """Train ``learner`` from ``progress`` to the end; the run's summary.  ``stop_requested`` (SIGINT/SIGTERM)
    is asked at every iteration boundary; a non-finite loss raises NonFiniteLossError naming the checkpoint."""
    r = Run(learner, progress, Path(run_dir), logger, stop_requested or (lambda: False), on_log)
    a = learner.cfg.algorithm
    p, cap = int(a.gan.pretrain_iterations) if learner.needs_gan else 0, int(a.actor_critic.max_iterations)
    bar = tqdm(total=p + cap, initial=progress.step, disable=not show_progress, dynamic_ncols=True)
    start = time.perf_counter()
    try:
        last = gan_phase(r, p, bar, time.perf_counter())
        actor_critic_phase(r, cap, bar, last)
    except NonFiniteLossError as e:
        raise e.naming(r.run_dir / CHECKPOINT, progress.saved_at) from None
    finally:
        bar.close()
    r.save()
    noise = learner.noise
    return {
        "stopped_by": progress.stopped_by,
        "gan_iterations": progress.gan_iteration,
        "ac_iterations": progress.ac_iteration,
        "counts": dict(progress.counts),
        "ou_resets": int(noise.resets) if noise is not None else 0,
        "wall_s": round(time.perf_counter() - start, 2),
        # "captured", or why each phase's iterations ran eagerly (None: the learner has no GAN phase)
        **learner.graph_notes(),
    }


def gan_phase(r: Run, iterations: int, bar, last: float) -> float:
    progress = r.progress
    while progress.phase == "gan":
        maybe_interrupt(r)
        if progress.gan_iteration >= iterations:
            progress.start_actor_critic(r.learner.nets["actor"].state_dict())
            r.save()
            break
        r.learner.gan_iteration_step(progress)
        progress.gan_done()
        last = after_iteration(r, progress.gan_iteration, bar, last)
    return last


def actor_critic_phase(r: Run, cap: int, bar, last: float) -> None:
    progress = r.progress
    while progress.phase == "actor_critic":
        maybe_interrupt(r)
        if progress.ac_iteration >= cap:
            progress.finish("max_iterations")
            break
        stop = r.learner.ac_iteration_step(progress)
        progress.ac_done()
        if stop:
            progress.finish("terminal_threshold")
        last = after_iteration(r, progress.ac_iteration, bar, last)


def maybe_interrupt(r: Run) -> None:
    """At an iteration boundary: a stop asked by SIGINT/SIGTERM saves the checkpoint and ends the run."""
    if r.stop_requested():
        r.save()
        raise TrainingInterrupted(r.progress.where())


def after_iteration(r: Run, it: int, bar, last: float) -> float:
    cfg, progress = r.learner.cfg.run, r.progress
    bar.update(1)
    if it % cfg.log_every == 0:
        if r.learner.device.type == "cuda":
            torch.cuda.synchronize(r.learner.device)
        now = time.perf_counter()
        metrics = progress.log_point(it, 1000 * (now - last) / cfg.log_every)
        last = now
        if r.logger is not None:
            for k, v in metrics.items():
                r.logger.log_scalar(k, v, step=progress.step)
        if r.on_log is not None:
            r.on_log(progress, metrics)
        shown = {k.split("/")[-1]: f"{v:.3g}" for k, v in metrics.items() if k in SHOWN}
        bar.set_description(progress.phase.replace("actor_critic", "actor-critic"))
        bar.set_postfix(shown, refresh=False)
    if cfg.images_every and it % cfg.images_every == 0:
        save_images(r, f"{progress.phase}_{it:06d}")
    if cfg.checkpoint_every and it % cfg.checkpoint_every == 0:
        r.save()
    return last


@torch.no_grad()
def save_images(r: Run, tag: str, per_class: int = 8) -> Path:
    t = r.learner
    t.rewind_draws()  # the grid's states come from the training generator, as at an iteration boundary
    labels = torch.arange(t.n_classes, device=t.device).repeat_interleave(per_class)
    state = t.sampler.states_for(labels)
    rows = [state.round()]
    if r.progress.phase != "gan":
        rows.append(t.write(t.policy(state, labels)))
    grid = [torch.stack(row.split(per_class)) for row in rows]  # (rows, classes, per_class, 1, H, W)
    lines = [torch.cat([g[c] for g in grid]) for c in range(t.n_classes)]  # per class: states then writes
    path = write_png(r.run_dir / "images" / f"{tag}.png", grid_image(lines))
    if r.logger is not None and hasattr(r.logger, "log_image"):
        r.logger.log_image(tag, path)
    return path
