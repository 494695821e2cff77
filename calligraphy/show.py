"""``python -m calligraphy.show --out DIR``: PNG grids to look at what the data and the robot do.

Writes ``dataset.png`` (strokes per class, one row each), ``oracle.png`` (target | oracle replay
pairs per class) and ``random.png`` (what random actions write).  Ink is drawn black on white.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import cv2
import numpy as np
import torch

from envs import RobotWriter, WriterConfig

from .cli import one_line_errors
from .data import DEFAULT_CLASSES, StrokeDataset
from .oracle import oracle_actions


def grid_image(rows: list[torch.Tensor], scale: int = 3, gap: int = 2) -> np.ndarray:
    """Rows of (K, 1, H, W) {0,1} images -> one uint8 image, black ink on white, grey separators."""
    k = max(len(r) for r in rows)
    h, w = rows[0].shape[-2:]
    canvas = np.full((len(rows) * (h + gap) + gap, k * (w + gap) + gap), 160, np.uint8)
    for i, row in enumerate(rows):
        for j, img in enumerate(row):
            y, x = gap + i * (h + gap), gap + j * (w + gap)
            canvas[y : y + h, x : x + w] = (255 * (1.0 - img[0].clamp(0, 1).cpu().numpy())).astype(np.uint8)
    return cv2.resize(canvas, None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST)


def write_png(path: Path, image: np.ndarray) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(path), image):
        raise OSError(f"could not write {path}")
    return path


@one_line_errors
def main(argv=None) -> None:
    p = argparse.ArgumentParser(prog="python -m calligraphy.show", description=__doc__)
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
