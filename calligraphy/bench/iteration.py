"""``iteration``: the median wall time of one training iteration of each phase (synchronised), at
the config's batch."""

from __future__ import annotations

import statistics

import torch

from calligraphy.bench.timing import emit, times_ms
from calligraphy.config.compose import compose_config
from calligraphy.core.machine import describe
from calligraphy.learners.progress import RunProgress
from calligraphy.learners.registry import make_trainer

__all__ = ["bench_iterations"]


def bench_iterations(args) -> None:
    device = torch.device(args.device)
    # the discriminator's refresh every N actor-critic iterations is left out: the per-iteration work alone
    settings = ["logger=none", "run.progress=false", "algorithm.actor_critic.discriminator_every=0"]
    cfg = compose_config([f"device={args.device}", *settings, *args.overrides])
    trainer = make_trainer(cfg)
    progress = RunProgress()

    def gan_iteration():
        trainer.gan_iteration_step(progress)
        progress.gan_done()

    def ac_iteration():
        trainer.ac_iteration_step(progress)
        progress.ac_done()

    phases = {"gan": gan_iteration, "actor_critic": ac_iteration}
    for phase, fn in phases.items():
        if phase == "actor_critic":
            progress.start_actor_critic(trainer.nets["actor"].state_dict())
        times = times_ms(fn, device, args.iterations, warmup=args.warmup)
        row = {
            "bench": "iteration",
            "phase": phase,
            "device": str(device),
            "machine": describe(device),
            "batch": int(cfg.algorithm.batch_size),
            "overrides": list(args.overrides),
            "median_ms": round(statistics.median(times), 3),
            "p10_ms": round(times[len(times) // 10], 3),
            "p90_ms": round(times[(9 * len(times)) // 10], 3),
            "iterations": args.iterations,
            # "captured" or why not
            "cuda_graph": trainer.graph_notes()["cuda_graph" if phase == "actor_critic" else "gan_cuda_graph"],
        }
        emit(row, args.json)
