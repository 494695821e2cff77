"""Small helpers shared by the loss modules."""

from __future__ import annotations

import torch


def detached_metadata(**values: torch.Tensor) -> dict:
    """Metadata entries are reported, never back-propagated."""
    return {k: v.detach() for k, v in values.items()}
