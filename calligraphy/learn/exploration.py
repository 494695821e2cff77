"""The paper's exploration noise (section 3.5.2).

One Ornstein-Uhlenbeck process over the action vector, shared by every stroke of the batch (the
actor emits a whole stroke at once), advanced once per training iteration and reset every 1,000.
TorchRL's ``OrnsteinUhlenbeckProcessModule`` resets whenever an episode ends, which in a single-step
env is every step (ecosystem-notes.md), so this is its own small module.
"""

from __future__ import annotations

import math

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase


class _ActionNoise(TensorDictModuleBase):
    """What both noises share: ``forward`` adds ``draw``'s noise to ``action`` and clamps it to [0, 1];
    the host generator ``draw`` samples from is saved with the checkpoint."""

    action_key: str
    generator: torch.Generator

    def draw(self, shape, device) -> torch.Tensor:
        raise NotImplementedError

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        action = tensordict.get(self.action_key)
        noise = self.draw(action.shape, action.device).to(action.dtype)
        tensordict.set(self.action_key, (action + noise).clamp(0.0, 1.0))
        return tensordict

    def state_dict_extra(self) -> dict:
        return {"generator": self.generator.get_state()}

    def load_state_dict_extra(self, state: dict) -> None:
        self.generator.set_state(state["generator"])


class SharedOUNoise(_ActionNoise):
    """Adds x_t to ``action`` (clamped to [0, 1]); x_{t+1} = x_t + theta (mu - x_t) dt + sigma sqrt(dt) N(0, 1)."""

    def __init__(
        self,
        action_dim: int,
        theta=0.15,
        sigma=0.2,
        mu=0.0,
        dt=1.0,
        reset_every=1000,
        action_key="action",
        seed=0,
        batch_size: int | None = None,
    ):
        """``batch_size`` given: one independent process per batch position instead of one shared
        by the batch (not the paper's reading; ``exploration.shared: false``)."""
        super().__init__()
        self.in_keys = self.out_keys = [action_key]
        self.action_key = action_key
        self.theta, self.sigma, self.mu, self.dt, self.reset_every = theta, sigma, mu, dt, reset_every
        self.register_buffer(
            "state", torch.zeros(action_dim) if batch_size is None else torch.zeros(batch_size, action_dim)
        )
        self.register_buffer("steps", torch.zeros((), dtype=torch.long))  # iterations since the last reset
        self.register_buffer("resets", torch.zeros((), dtype=torch.long))
        self.generator = torch.Generator().manual_seed(seed)

    def reset(self) -> None:
        self.state.fill_(self.mu)
        self.steps.zero_()
        self.resets += 1

    def advance(self) -> torch.Tensor:
        """One step of the process (once per iteration); resets first every ``reset_every`` steps."""
        if self.reset_every and int(self.steps) >= self.reset_every:
            self.reset()
        noise = torch.randn(self.state.shape, generator=self.generator).to(self.state.device)
        self.state += self.theta * (self.mu - self.state) * self.dt + self.sigma * math.sqrt(self.dt) * noise
        self.steps += 1
        return self.state

    def draw(self, shape, device) -> torch.Tensor:
        """This iteration's noise: one step of the process (shared: the same x_t broadcast over the batch)."""
        return self.advance()


class GaussianNoise(_ActionNoise):
    """Not in the paper (``exploration.type: gaussian``): independent N(0, sigma^2) noise per stroke and
    coordinate, drawn afresh every iteration (clamped to [0, 1]).  The shared OU process moves the whole
    batch the same way, so the critic sees almost no action variation around the policy within a batch;
    per-sample noise gives it the local spread the deterministic policy gradient needs."""

    def __init__(self, action_dim: int, sigma=0.1, action_key="action", seed=0):
        super().__init__()
        self.in_keys = self.out_keys = [action_key]
        self.action_key, self.sigma = action_key, float(sigma)
        self.register_buffer("state", torch.zeros(action_dim))  # the last draw's mean, for the ou_norm metric
        self.register_buffer("resets", torch.zeros((), dtype=torch.long))  # never reset: kept for the run summary
        self.generator = torch.Generator().manual_seed(seed)

    def draw(self, shape, device) -> torch.Tensor:
        """This iteration's noise, one draw per stroke and coordinate."""
        noise = self.sigma * torch.randn(tuple(shape), generator=self.generator).to(device)
        self.state.copy_(noise.mean(0))
        return noise
