"""``writing``: strokes per second of the robot's writing, against the plain-torch renderer of the
same brush, or forward and backward through the differentiable writer."""

from __future__ import annotations

from dataclasses import replace

import torch

from calligraphy.bench.timing import check_device, emit, random_actions, time_backward, time_writes
from calligraphy.core.machine import describe
from envs import RobotWriter, WriterConfig
from envs.brush import ink_launch

__all__ = ["bench_writing"]

DEFAULT_BATCHES = {"cpu": {"fast": [256, 4096], "camera": [64]}, "cuda": {"fast": [4096, 65536], "camera": [64]}}


def _backward_row(base: WriterConfig, actions: torch.Tensor, warp_rate: float, machine, args) -> dict:
    return {
        "bench": "writing_backward",
        "device": str(actions.device),
        "machine": machine,
        "batch": actions.shape[0],
        "resolution": base.resolution,
        "forward_strokes_per_s": round(warp_rate, 1),
        "forward_backward_strokes_per_s": round(time_backward(RobotWriter(base), actions, args.min_seconds), 1),
        "what": "write (spline, IK, Warp FK, Warp brush) + backward of a weighted sum of the soft ink to the actions",
    }


def _forward_row(base: WriterConfig, actions: torch.Tensor, warp_rate: float, machine, args) -> dict:
    batch = actions.shape[0]
    ref_batch = min(batch, args.reference_batch) if args.reference_batch else batch
    ref_rate = time_writes(RobotWriter(replace(base, renderer="torch")), actions[:ref_batch], args.min_seconds)
    return {
        "bench": "writing",
        "device": str(actions.device),
        "machine": machine,
        "path": base.path,
        "batch": batch,
        "resolution": base.resolution,
        "ink_launch": ink_launch(base.brush, actions.device),
        "strokes_per_s": round(warp_rate, 1),
        "reference": "plain-torch renderer of the same brush",
        "reference_batch": ref_batch,
        "reference_strokes_per_s": round(ref_rate, 1),
        "speedup": round(warp_rate / ref_rate, 2),
    }


def bench_writing(args) -> None:
    device = check_device(args.device)
    machine = describe(device)
    paths = "fast" if args.backward else args.paths  # the camera path has no gradient (OpenCV)
    for path in paths.split(","):
        batches = [int(b) for b in args.batch.split(",")] if args.batch else DEFAULT_BATCHES[device.type][path]
        for batch in batches:
            base = WriterConfig(path=path)
            actions = random_actions(batch, base.n_waypoints, device)
            warp_rate = time_writes(RobotWriter(base), actions, args.min_seconds)
            row = (_backward_row if args.backward else _forward_row)(base, actions, warp_rate, machine, args)
            emit(row, args.json)
