"""Oracle replay: write each stroke from its own median waypoints and compare with the data set image.

``python -m calligraphy.tools.oracle --json`` replays the oracle waypoints of the test strokes (design.md 2:
the median resampled to i waypoints, z from the outline's half-width through the inverse width law)
through the simulated robot and prints the mean IoU per class and overall.  This is the ceiling of
how faithfully i waypoints can write a stroke with this brush; ``--calibrate`` searches the brush's
footprint on the training split (never the test split) for the values that raise that ceiling.
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
from dataclasses import replace

import torch

from calligraphy.core.cli import one_line_errors
from calligraphy.data import DEFAULT_CLASSES, StrokeDataset
from calligraphy.data.oracle import oracle_actions
from envs import RobotWriter, WriterConfig
from envs.env import iou


def replay(ds: StrokeDataset, writer: WriterConfig, device: str = "cpu", batch: int = 1024) -> torch.Tensor:
    """Per-stroke IoU (N,) between the data set image and the robot's replay of its oracle waypoints."""
    robot = RobotWriter(writer)
    actions = oracle_actions(ds, writer).to(device)
    images = ds.images.to(device)
    out = [
        iou(images[i : i + batch], robot.write(actions[i : i + batch]).image)[:, 0] for i in range(0, len(ds), batch)
    ]
    return torch.cat(out).cpu()


def per_class(ds: StrokeDataset, scores: torch.Tensor) -> dict:
    rows = {}
    for k, (letter, name) in enumerate(zip(ds.classes, ds.class_names)):
        s = scores[ds.labels == k]
        rows[letter] = {"name": name, "n": int(len(s)), "mean_iou": round(float(s.mean()), 4)}
    return rows


def calibrate(ds: StrokeDataset, base: WriterConfig, device: str) -> list[dict]:
    """Grid over the footprint (shape, tail) and the path interpolation; best first."""
    results = []
    grid = itertools.product(["catmull_rom", "linear"], ["teardrop", "disc"], [1.1, 1.25, 1.5, 2.0], [0.0, 0.15, 0.3])
    seen = set()
    for interp, shape, tail_length, tail_tip in grid:
        key = (interp, shape) + ((tail_length, tail_tip) if shape == "teardrop" else ())
        if key in seen:
            continue
        seen.add(key)
        brush = replace(base.brush, shape=shape, tail_length=tail_length, tail_tip=tail_tip)
        cfg = replace(base, interpolation=interp, brush=brush)
        score = float(replay(ds, cfg, device).mean())
        results.append(
            {
                "interpolation": interp,
                "shape": shape,
                "tail_length": tail_length,
                "tail_tip": tail_tip,
                "mean_iou": round(score, 4),
            }
        )
    return sorted(results, key=lambda r: -r["mean_iou"])


@one_line_errors
def main(argv=None) -> None:
    p = argparse.ArgumentParser(prog="python -m calligraphy.tools.oracle", description=__doc__)
    p.add_argument("--split", default="test")
    p.add_argument("--classes", default=",".join(DEFAULT_CLASSES))
    p.add_argument("--resolution", type=int, default=32)
    p.add_argument("--waypoints", type=int, default=6)
    p.add_argument("--interpolation", default=None, help="override the robot's path interpolation")
    p.add_argument("--shape", default=None, help="override the brush shape (teardrop, disc)")
    p.add_argument("--device", default="cpu")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--calibrate", action="store_true", help="grid-search the footprint on the training split")
    p.add_argument("--json", action="store_true")
    a = p.parse_args(argv)
    cfg = WriterConfig(resolution=a.resolution, n_waypoints=a.waypoints)
    if a.interpolation:
        cfg = replace(cfg, interpolation=a.interpolation)
    if a.shape:
        cfg = replace(cfg, brush=replace(cfg.brush, shape=a.shape))
    if a.calibrate:
        ds = StrokeDataset(classes=a.classes, split="train", resolution=a.resolution, seed=a.seed)
        for row in calibrate(ds, cfg, a.device):
            print(json.dumps(row))
        return
    ds = StrokeDataset(classes=a.classes, split=a.split, resolution=a.resolution, seed=a.seed)
    scores = replay(ds, cfg, a.device)
    out = {
        "split": a.split,
        "resolution": a.resolution,
        "waypoints": a.waypoints,
        "interpolation": cfg.interpolation,
        "brush": cfg.brush.__dict__,
        "per_class": per_class(ds, scores),
        "mean_iou": round(float(scores.mean()), 4),
        "n": len(ds),
    }
    if a.json:
        print(json.dumps(out, ensure_ascii=False))
    else:
        for letter, row in out["per_class"].items():
            print(f"{letter} {row['name']:<6} n={row['n']:<4} IoU {row['mean_iou']:.3f}")
        print(f"overall IoU {out['mean_iou']:.3f} over {out['n']} {a.split} strokes")


if __name__ == "__main__":
    sys.exit(main())
