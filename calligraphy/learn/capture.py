"""A training update run as it is, or as CUDA graphs: the one mechanism both updates share.

An update is a function of a TensorDict of the iteration's random draws (drawn on the host from the
run's generators) that does its work on the device and returns a TensorDict.  On the CPU it runs as
it is.  On a GPU it is captured with tensordict's ``CudaGraphModule`` (capturable Adam inside), one
graph per schedule (e.g. "actor and critic this iteration" or "actor only"), as TorchRL's sota
scripts capture their updates.  A capture the driver refuses (``algorithm.cuda_graph=auto``) warns,
and the same draws, then every later iteration, run uncaptured: the run makes the updates of a run
that never tried.  ``graph_note`` says which: "captured", or why the update runs uncaptured.
"""

from __future__ import annotations

import warnings
from typing import Callable

import tensordict.nn
import torch
from tensordict import TensorDict

WARMUP = 2  # uncaptured calls before CudaGraphModule captures (it captures on the last of them)


class CapturedUpdate:
    def __init__(
        self,
        body: Callable[..., TensorDict],
        unsupported: str | None,
        device: torch.device,
        strict: bool,
    ):
        """``body(draws, **schedule)``; ``unsupported``: why it cannot be captured (None: it is);
        ``strict`` (``algorithm.cuda_graph=true``): a refused capture is an error."""
        self.body, self.device, self.strict = body, device, strict
        self._capture = unsupported is None
        self.graph_note = unsupported or "captured"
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
                fn = tensordict.nn.CudaGraphModule(fn, in_keys=[], out_keys=[], warmup=WARMUP, device=self.device)
            self._calls[key] = fn
        fn = self._calls[key]
        capturing = self.capture and fn.counter == WARMUP - 1  # CudaGraphModule captures on this call
        try:
            return fn(draws)
        except RuntimeError as e:  # a capture the driver refuses: the same function still trains uncaptured
            if not capturing or self.strict:
                raise
            warnings.warn(f"CUDA-graph capture failed, the update runs uncaptured: {e}", stacklevel=2)
            self.capture = False
            self.graph_note = f"capture failed: {str(e)[:200]}"
            return self.body(draws, **schedule)  # a failed capture ran nothing: the same draws


def graph_unsupported(cfg, why: str | None) -> str | None:
    """Why an update runs uncaptured under ``algorithm.cuda_graph`` (auto, true or false), given ``why``
    the run cannot hold a graph (None: it can); true with a reason is refused."""
    mode = cuda_graph_mode(cfg)
    if mode == "false":
        return "algorithm.cuda_graph=false"
    if why is not None and mode == "true":
        raise ValueError(f"algorithm.cuda_graph=true, but this run cannot use a CUDA graph: {why}")
    return why


def writer_unsupported(device: torch.device, writer) -> str | None:
    """Why an update that writes with ``writer`` cannot be a CUDA graph (None: it can)."""
    if device.type != "cuda":
        return "CUDA graphs need a CUDA device"
    if not writer.capturable:
        return "the camera path and servo noise run on the host"
    return None


def cuda_graph_mode(cfg) -> str:
    """``algorithm.cuda_graph`` as "auto", "true" or "false" (anything else is refused)."""
    mode = str(cfg.algorithm.cuda_graph).lower()
    if mode not in ("auto", "true", "false"):
        raise ValueError(f"algorithm.cuda_graph must be auto, true or false, got {mode!r}")
    return mode


def read_back(out: TensorDict) -> dict[str, float]:
    """A TensorDict of scalars -> {"group/key": value}, in one host read (the iteration's one sync)."""
    flat = out.flatten_keys("/")
    keys = sorted(flat.keys())
    return dict(zip(keys, torch.stack([flat[k].float().reshape(()) for k in keys]).tolist()))


def optimizer_step(opt: torch.optim.Optimizer, out: TensorDict) -> torch.Tensor:
    """Backward of the sum of ``out``'s ``loss_*`` and ``opt``'s step (gradients back to None, TorchRL's
    pattern); the loss (detached), for the NaN guard to read with the rest."""
    loss = sum(v for k, v in out.items() if k.startswith("loss_"))
    loss.backward()
    opt.step()
    opt.zero_grad(set_to_none=True)
    return loss.detach()


def discriminator_step(loss, opt: torch.optim.Optimizer, td: TensorDict, finite: dict, values: dict, clip=None) -> None:
    """One WGAN discriminator step of ``loss`` (Eq. 4 or 7) on ``td``, then ``clip``'s (default: the same
    loss's) Lipschitz clip; its finite flag multiplied into ``finite["discriminator"]``, its outputs in ``values``."""
    out = loss(td)
    ok = torch.isfinite(optimizer_step(opt, out)).float()
    (clip or loss).clip_weights()
    finite["discriminator"] = finite.get("discriminator", 1.0) * ok
    values["discriminator"] = out.detach()
