"""Networks of the sub-action env's observation, for TorchRL's stock algorithms (``algorithm=ddpg|td3|sac|ppo``).

The observation is the target stroke, the canvas so far, the step index, the waypoints given so far
(where the brush is) and the class.  ``SubActionEncoder`` reads all of it: the two images stacked as the
channels of the paper's two convolutions (``ConvTrunk``), the step one-hot, the waypoints and a class
embedding, into one hidden layer.  The policy, Q-value and state-value networks are heads on encoders
of their own (no shared weights, so each algorithm's loss moves its own networks only).

``StrokeActor`` turns a policy into the project's actor, ``(image, label) -> (N, 3n)`` waypoints of the
whole stroke: it writes the K steps itself, so the evaluation, ``policy.pt`` and write.py take a
sub-action policy as they take the paper's actor.
"""

from __future__ import annotations

import torch
from torch import nn

from calligraphy.nets.models import ConvTrunk, _embedding, _with_label
from envs import RobotWriter

OBSERVATION_KEYS = ["observation", "written", "step", "waypoints", "label"]
# a fresh stochastic policy's spread before the tanh: softplus(-1.5) = 0.2, about a tenth of the box on either
# side of its centre (softplus(0) = 0.69 spreads its first strokes over the whole box, far from any target)
SCALE_BIAS = -1.5


class SubActionEncoder(nn.Module):
    def __init__(self, resolution, k, n_waypoints, n_classes, channels=(32, 64), hidden=256, embed_dim=16, slope=0.2):
        super().__init__()
        self.k = int(k)
        self.trunk = ConvTrunk(channels, slope, resolution, in_channels=2)
        self.embed = _embedding(n_classes, embed_dim)
        in_dim = self.trunk.out_features + self.k + 1 + 3 * n_waypoints + (embed_dim if self.embed is not None else 0)
        self.fc = nn.Linear(in_dim, hidden)
        self.act = nn.LeakyReLU(slope)
        self.out_features = hidden

    def forward(self, target, canvas, step, waypoints, label):
        lead = target.shape[:-3]  # a collector's (batch, time) or a flat batch
        images = torch.cat([target, canvas], dim=-3).reshape(-1, 2, *target.shape[-2:])
        step = nn.functional.one_hot(step.reshape(-1).long().clamp(0, self.k), self.k + 1).to(target.dtype)
        h = torch.cat([self.trunk(images), step, waypoints.reshape(len(step), -1)], dim=-1)
        h = _with_label(h, label.reshape(-1), self.embed)
        return self.act(self.fc(h)).reshape(*lead, -1)


class SubActionPolicy(nn.Module):
    """Observation -> the next sub-action's numbers: ``outputs=action_dim`` in [0, 1] (a deterministic
    policy: DDPG, TD3), or ``2 * action_dim`` (loc, scale) of a TanhNormal over [0, 1] (SAC, PPO)."""

    def __init__(self, encoder: SubActionEncoder, action_dim: int, stochastic: bool):
        super().__init__()
        self.encoder, self.action_dim, self.stochastic = encoder, int(action_dim), bool(stochastic)
        self.head = nn.Linear(encoder.out_features, (2 if stochastic else 1) * self.action_dim)
        # the DDPG paper's final-layer init: a fresh policy writes near the middle of the box, off the sigmoid's
        # flat ends, whatever it is shown
        nn.init.uniform_(self.head.weight, -3e-3, 3e-3)
        nn.init.zeros_(self.head.bias)

    def forward(self, target, canvas, step, waypoints, label):
        out = self.head(self.encoder(target, canvas, step, waypoints, label))
        if not self.stochastic:
            return torch.sigmoid(out)
        loc, scale = out.chunk(2, dim=-1)
        return loc, nn.functional.softplus(scale + SCALE_BIAS) + 1e-4

    def deterministic(self, target, canvas, step, waypoints, label) -> torch.Tensor:
        """The action without exploration: a stochastic policy's TanhNormal median, (tanh(loc) + 1) / 2."""
        out = self.forward(target, canvas, step, waypoints, label)
        return (torch.tanh(out[0]) + 1) / 2 if self.stochastic else out


class SubActionValue(nn.Module):
    """Observation (and, for a Q-value, the action) -> one number."""

    def __init__(self, encoder: SubActionEncoder, action_dim: int = 0, hidden: int = 256, slope: float = 0.2):
        super().__init__()
        self.encoder = encoder
        self.head = nn.Sequential(
            nn.Linear(encoder.out_features + action_dim, hidden), nn.LeakyReLU(slope), nn.Linear(hidden, 1)
        )

    def forward(self, target, canvas, step, waypoints, label, action=None):
        h = self.encoder(target, canvas, step, waypoints, label)
        return self.head(h if action is None else torch.cat([h, action], dim=-1))


class StrokeActor(nn.Module):
    """A sub-action policy as the project's actor: (N, 1, H, W) images and labels -> (N, 3n) the whole
    stroke's waypoints, the policy's deterministic action at each of the K steps on the canvas the
    robot has written so far (as the env does; the writing of all n waypoints is the canvas after step K)."""

    def __init__(self, policy: SubActionPolicy, writer: RobotWriter, k: int):
        super().__init__()
        self.policy, self.writer, self.k = policy, writer, int(k)

    def forward(self, image: torch.Tensor, label: torch.Tensor) -> torch.Tensor:
        b, n = len(image), self.writer.config.n_waypoints
        m = n // self.k
        waypoints = torch.zeros(b, n, 3, device=image.device, dtype=image.dtype)
        canvas = torch.zeros_like(image)
        for t in range(self.k):
            step = torch.full((b, 1), t, dtype=torch.int64, device=image.device)
            action = self.policy.deterministic(image, canvas, step, waypoints, label)
            waypoints = waypoints.clone()
            waypoints[:, t * m : (t + 1) * m] = action.reshape(b, m, 3)
            if t + 1 < self.k:
                given = (t + 1) * m
                prefix = waypoints[:, :given].reshape(b, 3 * given)
                canvas = self.writer.write(prefix, check=False, n_waypoints=given).image
        return waypoints.reshape(b, 3 * n)
