"""The one place where torch tensors meet Warp kernels.

Tensors are wrapped without copies (``wp.from_torch``) and kernels are launched on torch's current
CUDA stream, so a Warp launch is ordered with the torch work around it and needs no synchronisation.
"""

from __future__ import annotations

import os
from typing import Sequence

import torch

_initialised = False


def _warp():
    global _initialised
    import warp as wp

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
    return wp.from_torch(t, dtype=dtype) if dtype is not None else wp.from_torch(t)


def launch(kernel, dim: Sequence[int], inputs: Sequence, device: torch.device) -> None:
    """Launch ``kernel`` over ``dim`` on ``device``; tensors in ``inputs`` must already be wrapped."""
    wp = _warp()
    device = torch.device(device)
    if device.type == "cuda":
        stream = wp.stream_from_torch(torch.cuda.current_stream(device))
        wp.launch(kernel, dim=tuple(dim), inputs=list(inputs), device=stream.device, stream=stream)
    elif device.type == "cpu":
        wp.launch(kernel, dim=tuple(dim), inputs=list(inputs), device="cpu")
    else:
        raise ValueError(f"unsupported device {device}; Warp kernels run on cpu or cuda")


def warp_module():
    """The initialised ``warp`` module (for kernels defined elsewhere)."""
    return _warp()
