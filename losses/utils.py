"""Small helpers shared by the loss modules."""

from __future__ import annotations

import warnings

import torch
from tensordict import TensorDictBase
from tensordict.utils import NestedKey
from torchrl.objectives import LossModule


def detached_metadata(**values: torch.Tensor) -> dict:
    """Metadata entries are reported, never back-propagated."""
    return {k: v.detach() for k, v in values.items()}


def convert_without_target(loss: LossModule, module, name: str) -> None:
    """``convert_to_functional`` for a network that has no target copy.

    The task is single-step (nothing is bootstrapped), so no loss here keeps target parameters and
    none declares a ``target_<name>_params`` attribute; TorchRL warns about the missing declaration
    all the same, and only that warning is silenced.
    """
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=f"The name target_{name}_params wasn't part of the annotations")
        loss.convert_to_functional(module, name, create_target_params=False)


def without(keys, drop) -> list[NestedKey]:
    """``keys`` less those in ``drop``, order kept (what a network reads that another does not write)."""
    drop = set(drop)
    return [k for k in keys if k not in drop]


def require_in_keys(loss: LossModule, tensordict: TensorDictBase) -> None:
    """A loss names the keys its input lacks (``TensorDict.get`` would hand back ``None``)."""
    present = set(tensordict.keys(True, True))
    missing = [k for k in loss.in_keys if k not in present]
    if missing:
        raise KeyError(
            f"{type(loss).__name__} needs {missing} in its input TensorDict (its in_keys: {list(loss.in_keys)})"
        )
