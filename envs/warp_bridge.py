"""The one place where torch tensors meet Warp kernels.

Tensors are wrapped without copies (``wp.from_torch``) and kernels are launched on torch's current
CUDA stream, so a Warp launch is ordered with the torch work around it and needs no synchronisation.
"""

from __future__ import annotations

import os
import threading
from typing import Sequence

import torch
import warp as wp

_initialised = False
_INIT_LOCK = threading.Lock()  # a page's threads may write at once: Warp is initialised by one of them
# one launch at a time in a process: two threads' CPU tiled launches at once crash inside Warp (a
# segmentation fault, tests/test_concurrent_writes.py), and a module's first launch builds it; a CUDA
# launch only queues work on torch's stream, so holding the lock costs it microseconds
_LAUNCH_LOCK = threading.RLock()


def _warp():
    global _initialised
    if not _initialised:
        with _INIT_LOCK:
            if not _initialised:
                # Warp greets and logs every module load at INFO; keep users' consoles for their own metrics
                if os.environ.get("CALLIGRAPHY_WARP_VERBOSE", "0") != "1":
                    wp.config.log_level = wp.LOG_WARNING
                wp.init()
                _initialised = True
    return wp


def as_warp(t: torch.Tensor, dtype=None):
    """Zero-copy view of a contiguous tensor (``dtype`` for vector types, e.g. ``wp.vec3``)."""
    wp = _warp()
    if not t.is_contiguous():
        raise ValueError("Warp kernels need contiguous tensors")
    t = t.detach()  # the same storage; autograd is the caller's business (envs.brush, envs.arm)
    return wp.from_torch(t, dtype=dtype) if dtype is not None else wp.from_torch(t)


def launch(
    kernel,
    dim: Sequence[int],
    inputs: Sequence,
    device: torch.device,
    adj_inputs: Sequence | None = None,
    block_dim: int | None = None,
) -> None:
    """Launch ``kernel`` over ``dim`` on ``device``; tensors in ``inputs`` must already be wrapped.

    With ``block_dim`` this is a tiled launch (``wp.launch_tiled``): ``block_dim`` threads per entry of
    ``dim``, the kernel's last thread index their lane (on a CPU Warp runs one lane a block).

    With ``adj_inputs`` (one entry per kernel argument: a wrapped gradient buffer for an array, 0 for
    a scalar, None for an array without a gradient) this is the kernel's adjoint launch: Warp replays
    the kernel and accumulates the gradients of ``inputs`` into ``adj_inputs`` from those of its outputs.
    """
    wp = _warp()
    device = torch.device(device)
    extra = {} if adj_inputs is None else {"adj_inputs": list(adj_inputs), "adjoint": True}
    go = wp.launch
    if block_dim is not None:
        go, extra = wp.launch_tiled, {**extra, "block_dim": int(block_dim)}
    if device.type not in ("cuda", "cpu"):
        raise ValueError(f"unsupported device {device}; Warp kernels run on cpu or cuda")
    with _LAUNCH_LOCK:
        if device.type == "cuda":
            stream = wp.stream_from_torch(torch.cuda.current_stream(device))
            go(kernel, dim=tuple(dim), inputs=list(inputs), device=stream.device, stream=stream, **extra)
        else:
            go(kernel, dim=tuple(dim), inputs=list(inputs), device="cpu", **extra)


def scalar_type(dtype: torch.dtype):
    """The Warp scalar type of the kernels for tensors of ``dtype`` (float64 for gradient checks)."""
    wp = _warp()
    return wp.float64 if dtype == torch.float64 else wp.float32


def kernel_dtype(t: torch.Tensor) -> torch.Tensor:
    """``t`` as the kernels take it: float64 stays float64 (gradient checks), anything else is float32."""
    return t.contiguous() if t.dtype in (torch.float32, torch.float64) else t.float().contiguous()


def warp_module():
    """The initialised ``warp`` module (for kernels defined elsewhere)."""
    return _warp()
