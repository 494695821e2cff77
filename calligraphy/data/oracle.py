"""The oracle's actions: each stroke's own median waypoints, as the writer's action vector."""

from __future__ import annotations

import torch

from calligraphy.data.dataset import StrokeDataset
from envs import WriterConfig


def oracle_actions(ds: StrokeDataset, writer: WriterConfig) -> torch.Tensor:
    wps = ds.oracle_waypoints(writer.n_waypoints, r_min=writer.brush.r_min, r_max=writer.brush.r_max)
    return wps.reshape(len(ds), -1)
