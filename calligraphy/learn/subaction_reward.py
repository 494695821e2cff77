"""The sub-action GAN reward (the paper's section 5 remedy): a discriminator of partial strokes, D(canvas | t, class).

D is the paper's discriminator (``calligraphy.nets.models.Discriminator``) whose class embedding has one
entry per (class, step) pair, so one network judges the first t/K of a stroke of each class.  Its real
side is the data's strokes in part (``PartialStrokes``); its fake side is the canvases the policy leaves
after each step.  It trains by the project's WGAN loss (Eq. 4 with its Lipschitz constraint,
``losses.WGANDiscriminatorLoss``) as the policy writes, and the env pays its score of each step's canvas
(``SubActionScore``, a ``StepScore``: per step, or its change with ``reward_timing=dense``).
"""

from __future__ import annotations

import torch
from tensordict import TensorDict
from torch import nn

from calligraphy.learn.capture import discriminator_step
from calligraphy.learn.partial_strokes import PartialStrokes
from envs.rewards import StepScore


def step_class(label: torch.Tensor, step: torch.Tensor, k: int) -> torch.Tensor:
    """(B,) classes and (B,) steps in 1..K -> (B,) the discriminator's (class, step) index."""
    return label.long().reshape(-1) * k + step.long().reshape(-1) - 1


class SubActionScore(StepScore):
    """D(canvas | t, class) after step t; 0 on the clean board (step 0), where every canvas is blank."""

    def __init__(self, discriminator: nn.Module, k: int):
        self.discriminator, self.k = discriminator, int(k)

    @torch.no_grad()
    def __call__(self, target, canvas, step, label):
        step = step.reshape(-1)
        score = self.discriminator(canvas, step_class(label, step.clamp_min(1), self.k))
        return torch.where(step[:, None] > 0, score, torch.zeros_like(score))


class SubActionDiscriminator:
    """D of partial strokes with its loss and optimiser: ``train`` takes WGAN steps on written canvases."""

    def __init__(self, partial: PartialStrokes, loss, optimizer: torch.optim.Optimizer, steps: int, seed: int):
        self.partial, self.loss, self.optimizer, self.steps = partial, loss, optimizer, int(steps)
        self.rng = torch.Generator().manual_seed(seed)

    @property
    def k(self) -> int:
        return self.partial.k

    def batch(self, canvas: torch.Tensor, label: torch.Tensor, step: torch.Tensor) -> TensorDict:
        """The loss's input: real partial strokes of the canvases' classes and steps against the canvases."""
        real = self.partial.sample(label, step, self.rng)
        return TensorDict(
            {"real": real, "generated": canvas, "label": step_class(label, step, self.k)}, batch_size=[len(canvas)]
        )

    def train(self, canvas: torch.Tensor, label: torch.Tensor, step: torch.Tensor) -> dict[str, float]:
        """``steps`` WGAN steps on canvases (B, 1, H, W) written after ``step`` (B,) of strokes of ``label``
        (B,); the last step's losses and scores, and ``finite`` (0.0 where a loss was not finite)."""
        finite, values = {}, {}
        for _ in range(self.steps):
            discriminator_step(self.loss, self.optimizer, self.batch(canvas, label, step), finite, values)
        out = {k: float(v) for k, v in values["discriminator"].items()}
        return {**out, "finite": float(finite["discriminator"])}
