"""A training update run as it is, or as CUDA graphs: the one mechanism both updates share.

An update is a function of a TensorDict of the iteration's random draws (drawn on the host from the
run's generators) that does its work on the device and returns a TensorDict.  On the CPU it runs as
it is.  On a GPU it is captured with tensordict's ``CudaGraphModule`` (capturable Adam inside), one
graph per schedule (e.g. "actor and critic this iteration" or "actor only"), as TorchRL's sota
scripts capture their updates.  A capture the driver refuses (``algorithm.cuda_graph=auto``) warns,
and the same draws, then every later iteration, run uncaptured: the run makes the updates of a run
that never tried.
"""

from __future__ import annotations

import warnings
from typing import Callable

import torch
from tensordict import TensorDict

WARMUP = 2  # uncaptured calls before CudaGraphModule captures (it captures on the last of them)


class CapturedUpdate:
    def __init__(
        self,
        body: Callable[..., TensorDict],
        capture: bool,
        device: torch.device,
        strict: bool,
        on_refused: Callable[[str], None],
    ):
        """``body(draws, **schedule)``; ``strict`` (``algorithm.cuda_graph=true``): a refused capture is an
        error; ``on_refused(message)`` records why the update now runs uncaptured."""
        self.body, self.device, self.strict, self.on_refused = body, device, strict, on_refused
        self._capture = capture
        self._calls: dict[tuple, object] = {}  # one function (a CUDA graph when captured) per schedule

    @property
    def capture(self) -> bool:
        return self._capture

    @capture.setter
    def capture(self, value: bool) -> None:
        if value != self._capture:
            self._capture, self._calls = value, {}  # the functions made the other way go

    def __call__(self, draws: TensorDict, **schedule) -> TensorDict:
        key = tuple(sorted(schedule.items()))
        if key not in self._calls:
            fn = lambda td: self.body(td, **schedule)  # noqa: E731
            if self.capture:
                from tensordict.nn import CudaGraphModule

                fn = CudaGraphModule(fn, in_keys=[], out_keys=[], warmup=WARMUP, device=self.device)
            self._calls[key] = fn
        fn = self._calls[key]
        capturing = self.capture and fn.counter == WARMUP - 1  # CudaGraphModule captures on this call
        try:
            return fn(draws)
        except RuntimeError as e:  # a capture the driver refuses: the same function still trains uncaptured
            if not capturing or self.strict:
                raise
            warnings.warn(f"CUDA-graph capture failed, the update runs uncaptured: {e}")
            self.capture = False
            self.on_refused(f"capture failed: {str(e)[:200]}")
            return self.body(draws, **schedule)  # a failed capture ran nothing: the same draws
