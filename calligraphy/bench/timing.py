"""The clocks the benchmarks share: synchronised wall times, strokes per second, and one output row."""

from __future__ import annotations

import json
import statistics
import time

import torch

from envs import RobotWriter

__all__ = ["check_device", "emit", "median_ms", "random_actions", "sync", "time_backward", "time_writes", "times_ms"]


def sync(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize(device)


def check_device(name: str) -> torch.device:
    device = torch.device(name)
    if device.type == "cuda" and not torch.cuda.is_available():
        raise SystemExit("--device cuda asked for, but torch sees no CUDA device")
    return device


def emit(row: dict, as_json: bool) -> None:
    """One result: a JSON object per line, or key=value pairs."""
    print(json.dumps(row) if as_json else "  ".join(f"{k}={v}" for k, v in row.items()), flush=True)


def random_actions(batch: int, n_waypoints: int, device, seed: int = 0) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    return torch.rand(batch, 3 * n_waypoints, generator=g).to(device)


def _rate(step, device: torch.device, strokes: int, min_seconds: float, max_repeats: int) -> float:
    """Strokes per second of ``step`` (``strokes`` a call), after one warm-up call."""
    step()  # compile kernels, warm caches
    sync(device)
    repeats, start = 0, time.perf_counter()
    while True:
        step()
        repeats += 1
        sync(device)
        elapsed = time.perf_counter() - start
        if elapsed >= min_seconds or repeats >= max_repeats:
            return repeats * strokes / elapsed


def time_writes(writer: RobotWriter, actions: torch.Tensor, min_seconds: float, max_repeats: int = 50) -> float:
    """Strokes per second of ``writer.write`` on ``actions`` (after one warm-up call)."""
    return _rate(lambda: writer.write(actions), actions.device, actions.shape[0], min_seconds, max_repeats)


def time_backward(writer: RobotWriter, actions: torch.Tensor, min_seconds: float, max_repeats: int = 50) -> float:
    """Strokes per second of a write and the backward pass of a loss on its soft ink to the actions."""
    device = actions.device
    weights = torch.rand((actions.shape[0], 1, writer.config.resolution, writer.config.resolution), device=device)

    def step():
        a = actions.detach().requires_grad_(True)
        (writer.write(a, check=False).ink * weights).sum().backward()

    return _rate(step, device, actions.shape[0], min_seconds, max_repeats)


def times_ms(fn, device, repeats: int, warmup: int = 1) -> list[float]:
    """Sorted wall times in ms of ``repeats`` synchronised calls of ``fn``, after ``warmup`` untimed ones."""
    for _ in range(warmup):
        fn()
    sync(device)
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        sync(device)
        times.append(1000 * (time.perf_counter() - start))
    return sorted(times)


def median_ms(fn, device, repeats: int) -> float:
    return round(statistics.median(times_ms(fn, device, repeats)), 3)
