"""``iteration``: the median wall time of one training iteration of each phase (synchronised), at
the config's batch."""

from __future__ import annotations

import statistics
import tempfile

import torch

from calligraphy.bench.timing import emit, times_ms
from calligraphy.config.compose import compose_config
from calligraphy.core.machine import describe
from calligraphy.learners.registry import make_trainer

__all__ = ["bench_iterations"]


def bench_iterations(args) -> None:
    device = torch.device(args.device)
    cfg = compose_config([f"device={args.device}", "logger=none", "run.progress=false", *args.overrides])
    trainer = make_trainer(cfg, tempfile.mkdtemp(prefix="bench-"))
    phases = {"gan": trainer.gan_iteration_step, "actor_critic": lambda: trainer.ac_iteration_step()}
    for phase, fn in phases.items():
        if phase == "actor_critic":
            trainer.phase = "actor_critic"
            trainer.cfg.algorithm.actor_critic.discriminator_every = 0  # time the per-iteration work alone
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
            "cuda_graph": trainer.graph_note if phase == "actor_critic" else trainer.gan_graph_note,
        }
        emit(row, args.json)
