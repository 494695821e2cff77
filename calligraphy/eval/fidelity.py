"""Fidelity (design.md 5; the paper does not measure it): does the policy write the stroke it is shown?

The policy is shown each held-out test stroke image and writes it with the simulated robot.  Two
numbers per class and overall:

- ``iou``: mean IoU between the input image and the written image;
- ``waypoint_dist``: mean over strokes of the mean per-waypoint Euclidean distance in (u, v, z)
  between the policy's waypoints and the oracle's (the median resampled, z from the half-width);
  ``waypoint_dist_reversed_min`` takes per stroke the smaller of that and the distance to the oracle
  in reverse order, since a stroke written backwards leaves the same ink.

A policy that writes one good stroke whatever it is shown scores well on FID and badly here.
"""

from __future__ import annotations

from typing import Callable

import torch

from calligraphy.data.oracle import oracle_actions
from envs import RobotWriter, WriterConfig
from envs.env import iou

EVAL_NOISE_SEED = 0  # the servo noise of every fidelity row's writes (noise_generator)

__all__ = ["fidelity", "fidelity_from_actions", "folder_fidelity", "oracle_fidelity"]

Policy = Callable[[torch.Tensor, torch.Tensor], torch.Tensor]


def _waypoint_distances(actions: torch.Tensor, oracle: torch.Tensor, n: int) -> tuple[torch.Tensor, torch.Tensor]:
    a, o = actions.reshape(len(actions), n, 3).double(), oracle.reshape(len(oracle), n, 3).double()
    forward = (a - o).norm(dim=-1).mean(dim=1)
    backward = (a - o.flip(1)).norm(dim=-1).mean(dim=1)
    return forward, torch.minimum(forward, backward)


def _summary(scores: dict[str, torch.Tensor], mask: torch.Tensor) -> dict:
    row = {"n": int(mask.sum())}
    for key, value in scores.items():
        row[key] = round(float(value[mask].mean()), 4) if row["n"] else None
    return row


def noise_generator(device) -> torch.Generator:
    """The servo noise of an evaluation's writes (when the robot has any): from a fixed seed, so a
    fidelity row depends on the actions alone, not on what drew from torch's generator before it (a
    fit computed just now or read from the cache, a resumed run or an uninterrupted one)."""
    return torch.Generator(device=device).manual_seed(EVAL_NOISE_SEED)


def fidelity_from_actions(
    actions: torch.Tensor, dataset, writer_config: WriterConfig, device: str = "cpu", batch: int = 1024
) -> dict:
    """Score given actions (N, 3 * n_waypoints), one per stroke of ``dataset``, in order."""
    n = writer_config.n_waypoints
    actions = actions.detach().float().cpu()
    if actions.shape != (len(dataset), 3 * n):
        raise ValueError(f"expected actions of shape {(len(dataset), 3 * n)}, got {tuple(actions.shape)}")
    robot = RobotWriter(writer_config)
    images = dataset.images
    ious = []
    noise = noise_generator(device)
    for i in range(0, len(dataset), batch):
        written = robot.write(actions[i : i + batch].to(device), generator=noise).image
        ious.append(iou(images[i : i + batch].to(device), written)[:, 0].cpu())
    oracle = oracle_actions(dataset, writer_config)
    dist, dist_rev = _waypoint_distances(actions, oracle, n)
    scores = {"iou": torch.cat(ious).double(), "waypoint_dist": dist, "waypoint_dist_reversed_min": dist_rev}
    labels = dataset.labels.cpu()
    out = {}
    for k, (letter, name) in enumerate(zip(dataset.classes, dataset.class_names)):
        out[letter] = {"name": name, **_summary(scores, labels == k)}
    out["all"] = _summary(scores, torch.ones_like(labels, dtype=torch.bool))
    return out


@torch.no_grad()
def fidelity(policy: Policy, dataset, writer_config: WriterConfig, device: str = "cpu", batch: int = 1024) -> dict:
    """``policy(images (B, 1, H, W), labels (B,)) -> actions (B, 3 * n_waypoints)`` in [0, 1] writes
    every stroke of ``dataset`` (the held-out test split); per class (by letter) and "all":
    ``n``, ``iou``, ``waypoint_dist``, ``waypoint_dist_reversed_min``."""
    parts = []
    for i in range(0, len(dataset), batch):
        images = dataset.images[i : i + batch].to(device)
        labels = dataset.labels[i : i + batch].to(device)
        parts.append(torch.as_tensor(policy(images, labels)).detach().float().cpu())
    n_dims = 3 * writer_config.n_waypoints
    actions = torch.cat(parts) if parts else torch.zeros(0, n_dims)
    return fidelity_from_actions(actions, dataset, writer_config, device, batch)


def oracle_fidelity(dataset, writer_config: WriterConfig, device: str = "cpu") -> dict:
    """The ceiling: the oracle's own waypoints as the policy (IoU ceiling, waypoint distance 0)."""
    return fidelity_from_actions(oracle_actions(dataset, writer_config), dataset, writer_config, device)


@torch.no_grad()
def folder_fidelity(
    policy: Policy,
    images: torch.Tensor,
    letters: list[str],
    run_classes,
    writer_config: WriterConfig,
    device: str = "cpu",
    batch: int = 1024,
) -> dict:
    """IoU of ``policy`` writing stroke images from elsewhere (a user's folder: no medians, so no
    waypoint distance), per class letter and "all"; ``letters`` (N,) the class of each image, which
    must be one the run writes (``run_classes``, the label order of its networks)."""
    run_classes = list(run_classes)
    unknown = sorted(set(letters) - set(run_classes))
    if unknown:
        raise ValueError(f"the folder holds classes {unknown} that the run does not write (it writes {run_classes})")
    labels = torch.tensor([run_classes.index(c) for c in letters])
    robot = RobotWriter(writer_config)
    scores = []
    noise = noise_generator(device)
    for i in range(0, len(images), batch):
        x, y = images[i : i + batch].to(device), labels[i : i + batch].to(device)
        actions = torch.as_tensor(policy(x, y)).detach().float()
        scores.append(iou(x, robot.write(actions, generator=noise).image)[:, 0].cpu())
    scores = torch.cat(scores).double()
    out = {}
    for c in dict.fromkeys(letters):
        mask = torch.tensor([l == c for l in letters])
        out[c] = {"n": int(mask.sum()), "iou": round(float(scores[mask].mean()), 4)}
    out["all"] = {"n": len(letters), "iou": round(float(scores.mean()), 4)}
    return out
