"""``python -m calligraphy.tools.show --out DIR``: PNG grids to look at what the data and the robot do.

Writes ``dataset.png`` (strokes per class, one row each), ``oracle.png`` (target | oracle replay
pairs per class) and ``random.png`` (what random actions write).  Ink is drawn black on white.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import torch

from calligraphy.core.cli import one_line_errors
from calligraphy.core.images import grid_image, write_png
from calligraphy.data import DEFAULT_CLASSES, StrokeDataset
from calligraphy.data.oracle import oracle_actions
from envs import RobotWriter, WriterConfig


@one_line_errors
def main(argv=None) -> None:
    p = argparse.ArgumentParser(prog="python -m calligraphy.tools.show", description=__doc__)
    p.add_argument("--out", default="show")
    p.add_argument("--classes", default=",".join(DEFAULT_CLASSES))
    p.add_argument("--per-class", type=int, default=12)
    p.add_argument("--resolution", type=int, default=32)
    p.add_argument("--seed", type=int, default=0)
    a = p.parse_args(argv)
    out = Path(a.out)
    ds = StrokeDataset(classes=a.classes, split="test", resolution=a.resolution, seed=a.seed)
    cfg = WriterConfig(resolution=a.resolution)
    robot = RobotWriter(cfg)
    picks = [torch.nonzero(ds.labels == k)[: a.per_class, 0] for k in range(len(ds.classes))]
    write_png(out / "dataset.png", grid_image([ds.images[i] for i in picks]))
    actions = oracle_actions(ds, cfg)
    pairs = []
    for i in picks:
        half = i[: max(1, a.per_class // 2)]
        replay = robot.write(actions[half]).image
        pairs.append(torch.stack([ds.images[half], replay], dim=1).flatten(0, 1))
    write_png(out / "oracle.png", grid_image(pairs))
    g = torch.Generator().manual_seed(a.seed)
    rand = robot.write(torch.rand(len(picks) * a.per_class, cfg.action_size, generator=g)).image
    write_png(out / "random.png", grid_image(list(rand.split(a.per_class))))
    print(f"wrote {out / 'dataset.png'}, {out / 'oracle.png'}, {out / 'random.png'}")


if __name__ == "__main__":
    sys.exit(main())
