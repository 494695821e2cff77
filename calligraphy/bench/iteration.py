"""``iteration``: the median wall time of one training iteration of each phase (synchronised), at
the config's batch: for several experiments and both ways of running an update (captured as a CUDA
graph, and uncaptured) in one process, so that the two times stand side by side."""

from __future__ import annotations

import statistics

import torch

from calligraphy.bench.timing import emit, times_ms
from calligraphy.config.compose import compose_config
from calligraphy.core.machine import describe
from calligraphy.learners.progress import RunProgress
from calligraphy.learners.registry import make_trainer

__all__ = ["bench_iterations"]

# the discriminator's refresh every N actor-critic iterations is left out: the per-iteration work alone
SETTINGS = ["logger=none", "run.progress=false", "algorithm.actor_critic.discriminator_every=0"]


def _phases(trainer, progress: RunProgress) -> dict:
    """phase -> (one iteration, the key of its note in ``graph_notes()``): a GAN pre-training iteration
    only where the learner pre-trains a GAN."""

    def gan_iteration():
        trainer.gan_iteration_step(progress)
        progress.gan_done()

    def ac_iteration():
        trainer.ac_iteration_step(progress)
        progress.ac_done()

    phases = {"actor_critic": (ac_iteration, "cuda_graph")}
    if trainer.graph_notes().get("gan_cuda_graph") is not None:
        phases = {"gan": (gan_iteration, "gan_cuda_graph"), **phases}
    return phases


def _bench_one(args, experiment: str | None, graphs: str) -> None:
    device = torch.device(args.device)
    chosen = [f"+experiment={experiment}"] if experiment else []
    cfg = compose_config(
        [f"device={args.device}", *SETTINGS, f"algorithm.cuda_graph={graphs}", *chosen, *args.overrides]
    )
    trainer = make_trainer(cfg)
    progress = RunProgress()
    for phase, (fn, note_key) in _phases(trainer, progress).items():
        if phase == "actor_critic":
            progress.start_actor_critic(trainer.nets["actor"].state_dict())
        times = times_ms(fn, device, args.iterations, warmup=args.warmup)
        note = trainer.graph_notes()[note_key]  # read after the run: a refused capture says so here
        row = {
            "bench": "iteration",
            "experiment": experiment or "paper",
            "learner": str(cfg.algorithm.name),
            "phase": phase,
            "cuda_graph_setting": graphs,
            "cuda_graph": note,  # "captured", or why the update ran uncaptured
            "device": str(device),
            "machine": describe(device),
            "batch": int(cfg.algorithm.batch_size),
            "overrides": list(args.overrides),
            "median_ms": round(statistics.median(times), 3),
            "p10_ms": round(times[len(times) // 10], 3),
            "p90_ms": round(times[(9 * len(times)) // 10], 3),
            "iterations": args.iterations,
        }
        emit(row, args.json)


def bench_iterations(args) -> None:
    experiments = [e or None for e in args.experiments.split(",")]
    for experiment in experiments:
        for graphs in args.graphs.split(","):
            _bench_one(args, experiment, graphs)
