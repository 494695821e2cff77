"""The loop of Algorithm 1: GAN pre-training, then the actor-critic until the stop rule, for any trainer.

It owns the schedule (the phase change, the iteration cap, the terminal threshold of Eq. 8-10 through
``trainer.ac_iteration_step``'s answer), the metric rows and the logger, the image grids, the
checkpoints on their schedule and the stop a signal asks for; a trainer (``calligraphy/learners/paper.py``
and its subclasses) supplies one iteration of each phase and its state (``calligraphy/run/state.py``).
"""

from __future__ import annotations

import time
from pathlib import Path

import torch

from calligraphy.core.images import grid_image, write_png
from calligraphy.run.state import save


class TrainingInterrupted(Exception):
    """SIGINT/SIGTERM asked the run to stop: it stopped at an iteration boundary, its checkpoint saved."""


SHOWN = {"train/loss_discriminator", "train/loss_generator", "train/loss_actor", "train/loss_critic", "train/reward"}


def run(t, progress: bool = True) -> dict:
    from tqdm.auto import tqdm

    a = t.cfg.algorithm
    p, cap = int(a.gan.pretrain_iterations) if t.needs_gan else 0, int(a.actor_critic.max_iterations)
    bar = tqdm(total=p + cap, initial=t.gan_iteration + t.ac_iteration, disable=not progress, dynamic_ncols=True)
    start, last = time.perf_counter(), time.perf_counter()
    try:
        while t.phase == "gan":
            maybe_interrupt(t)
            if t.gan_iteration >= p:
                t.phase = "actor_critic"
                t.actor_at_start = {k: v.detach().clone() for k, v in t.nets["actor"].state_dict().items()}
                save(t)
                break
            t.gan_iteration_step()
            last = after_iteration(t, t.gan_iteration, bar, last)
        while t.phase == "actor_critic":
            maybe_interrupt(t)
            if t.ac_iteration >= cap:
                t.phase, t.stopped_by = "done", "max_iterations"
                break
            if t.ac_iteration_step():
                t.phase, t.stopped_by = "done", "terminal_threshold"
            last = after_iteration(t, t.ac_iteration, bar, last)
    finally:
        bar.close()
    save(t)
    return {
        "stopped_by": t.stopped_by,
        "gan_iterations": t.gan_iteration,
        "ac_iterations": t.ac_iteration,
        "counts": dict(t.counts),
        "ou_resets": int(t.noise.resets) if t.noise is not None else 0,
        "wall_s": round(time.perf_counter() - start, 2),
        "cuda_graph": t.graph_note,  # "captured", or why the actor-critic iterations ran eagerly
        "gan_cuda_graph": t.gan_graph_note,  # the same for the GAN pre-training (None: no GAN iteration ran)
    }


def maybe_interrupt(t) -> None:
    """At an iteration boundary: a stop asked by SIGINT/SIGTERM saves the checkpoint and ends the run."""
    if t.stop_requested():
        save(t)
        raise TrainingInterrupted(t.where())


def after_iteration(t, it: int, bar, last: float) -> float:
    run = t.cfg.run
    bar.update(1)
    if it % run.log_every == 0:
        if t.device.type == "cuda":
            torch.cuda.synchronize(t.device)
        now = time.perf_counter()
        t.metrics["time/iteration_ms"] = 1000 * (now - last) / run.log_every
        last = now
        step = t.gan_iteration + t.ac_iteration
        t.history.append({"phase": t.phase, "iteration": it, **t.metrics})
        if t.logger is not None:
            for k, v in t.metrics.items():
                t.logger.log_scalar(k, v, step=step)
        shown = {k.split("/")[-1]: f"{v:.3g}" for k, v in t.metrics.items() if k in SHOWN}
        bar.set_description(t.phase.replace("actor_critic", "actor-critic"))
        bar.set_postfix(shown, refresh=False)
    if run.images_every and it % run.images_every == 0:
        save_images(t, f"{t.phase}_{it:06d}")
    if run.checkpoint_every and it % run.checkpoint_every == 0:
        save(t)
    return last


@torch.no_grad()
def save_images(t, tag: str, per_class: int = 8) -> Path:
    labels = torch.arange(t.n_classes, device=t.device).repeat_interleave(per_class)
    state = t.sampler.states_for(labels)
    rows = [state.round()]
    if t.phase != "gan":
        rows.append(t.write(t.policy(state, labels)))
    grid = [torch.stack(r.split(per_class)) for r in rows]  # (rows, classes, per_class, 1, H, W)
    lines = [torch.cat([g[c] for g in grid]) for c in range(t.n_classes)]  # per class: states then writes
    path = write_png(t.run_dir / "images" / f"{tag}.png", grid_image(lines))
    if t.logger is not None and hasattr(t.logger, "log_image"):
        t.logger.log_image(tag, path)
    return path
