"""Real strokes in part: the first t/K of a stroke of the data, written with the robot's own brush.

The data's medians give each stroke's writing order, so its waypoints (``StrokeDataset.oracle_waypoints``:
the median resampled by arc length, the press from the outline's width; or the fitter's waypoints) are in
the order a hand writes them.  The first t/K of a real stroke is the robot's writing of its first
t * n/K waypoints: exactly what the sub-action env's canvas is after t steps whose actions are those
waypoints (envs/env.py), so a discriminator of partial strokes compares like with like; at t = K it is
the writing of the whole stroke.
"""

from __future__ import annotations

import torch

from envs import RobotWriter


def render_partial(writer: RobotWriter, waypoints: torch.Tensor, t: int, k: int, batch: int = 1024) -> torch.Tensor:
    """(N, n, 3) strokes' waypoints -> (N, 1, H, W) the robot's writing of the first t/K of each."""
    n = waypoints.shape[1]
    if n % k or not 1 <= t <= k:
        raise ValueError(f"the first t/K of {n} waypoints needs K dividing {n} and 1 <= t <= K, got t={t}, K={k}")
    given = t * n // k
    prefix = waypoints[:, :given].reshape(len(waypoints), 3 * given)
    with torch.no_grad():
        return torch.cat([writer.write(c, check=False, n_waypoints=given).image for c in prefix.split(batch)])


class PartialStrokes:
    """Every stroke's first t/K for t = 1..K, written once; ``sample`` draws real partial strokes of
    given classes and steps (a discriminator's real side)."""

    def __init__(self, waypoints: torch.Tensor, labels: torch.Tensor, k: int, writer: RobotWriter, device):
        if len(waypoints) != len(labels) or len(labels) == 0:
            raise ValueError(f"need as many strokes as labels (at least one), got {len(waypoints)} and {len(labels)}")
        self.k, self.device = int(k), torch.device(device)
        order = torch.argsort(labels, stable=True)  # each class's strokes in one run, for sampling by class
        self.labels = labels[order].to(self.device)
        wps = waypoints[order].to(self.device)
        # (K, N, 1, H, W) as bytes: 3,600 strokes x 6 steps of 32 x 32 are 22 MB
        self.images = torch.stack([render_partial(writer, wps, t, self.k) for t in range(1, self.k + 1)]).to(
            torch.uint8
        )
        n_classes = int(self.labels.max()) + 1
        self.counts = torch.bincount(self.labels, minlength=n_classes)
        self.starts = torch.cumsum(self.counts, 0) - self.counts

    def sample(self, labels: torch.Tensor, steps: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
        """(B,) classes and (B,) steps in 1..K -> (B, 1, H, W) a random real stroke of each class, its first step/K."""
        labels, steps = labels.to(self.device).long(), steps.to(self.device).long().reshape(-1)
        if bool((self.counts[labels] == 0).any()):
            raise ValueError(f"no real strokes of class {int(labels[self.counts[labels] == 0][0])}")
        u = torch.rand(len(labels), generator=generator).to(self.device)
        pick = self.starts[labels] + (u * self.counts[labels]).long().clamp_max(self.counts[labels] - 1)
        return self.images[steps - 1, pick].float()
