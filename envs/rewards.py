"""What ``CalligraphyEnv`` rewards: a score of the canvas, and when it is paid.

A score is a function of the target, the canvas after a step, the step's index (0 for the clean board,
1..K after each of the K sub-actions) and the class: an image similarity (Eq. 11's cosine, or IoU) or a
``StepScore`` such as a discriminator conditioned on the step.  The timing turns scores into rewards:

* ``terminal``: the score of the finished stroke at step K, 0 before (K = 1: the paper's single-step reward);
* ``dense``: the score's change over the step, s_t - s_(t-1) (a potential-based shaping of ``terminal``:
  the episode's return is s_K - s_0, so both have the same best policy);
* ``per_step``: the score after every step.
"""

from __future__ import annotations

from typing import Callable

import torch

TIMINGS = ("terminal", "dense", "per_step")


def cosine_similarity(state: torch.Tensor, written: torch.Tensor) -> torch.Tensor:
    """Eq. 11: cosine similarity of the flattened images, (B, 1, H, W) x2 -> (B, 1)."""
    a, b = state.flatten(1), written.flatten(1)
    return (torch.nn.functional.cosine_similarity(a, b, dim=1, eps=1e-8))[:, None]


def iou(state: torch.Tensor, written: torch.Tensor) -> torch.Tensor:
    """Intersection over union of binarised images, (B, 1, H, W) x2 -> (B, 1); two blanks score 1."""
    a, b = state.flatten(1) >= 0.5, written.flatten(1) >= 0.5
    inter = (a & b).sum(1).float()
    union = (a | b).sum(1).float()
    return torch.where(union > 0, inter / union.clamp_min(1), torch.ones_like(union))[:, None]


REWARDS: dict[str, Callable] = {"cosine": cosine_similarity, "iou": iou}


class StepScore:
    """A score that knows which step it judges: ``(target, canvas, step (B, 1) long, label (B,)) -> (B, 1)``."""

    def __call__(
        self, target: torch.Tensor, canvas: torch.Tensor, step: torch.Tensor, label: torch.Tensor
    ) -> torch.Tensor:
        raise NotImplementedError


class Similarity(StepScore):
    """An image similarity ``(target, canvas) -> (B, 1)`` as a step score (the step and class play no part)."""

    def __init__(self, similarity: Callable):
        self.similarity = similarity

    def __call__(self, target, canvas, step, label):
        return self.similarity(target, canvas)


def as_step_score(reward: str | Callable | StepScore) -> StepScore:
    """The env's ``reward`` argument as a ``StepScore``: a name of ``REWARDS``, a similarity, or a step score."""
    if isinstance(reward, StepScore):
        return reward
    if isinstance(reward, str):
        if reward not in REWARDS:
            raise ValueError(f"unknown reward {reward!r}; expected one of {sorted(REWARDS)} or a callable")
        return Similarity(REWARDS[reward])
    if not callable(reward):
        raise ValueError(f"reward must be a name of {sorted(REWARDS)}, a callable or a StepScore, got {reward!r}")
    return Similarity(reward)


def timed_reward(timing: str, score: torch.Tensor, previous: torch.Tensor, last_step: bool) -> torch.Tensor:
    """The reward of a step whose canvas scores ``score`` after a canvas that scored ``previous``."""
    if timing == "dense":
        return score - previous
    if timing == "per_step" or last_step:
        return score
    return torch.zeros_like(score)
