"""Make tests/data/procedural_strokes/: stroke images from another source than the built-in data.

The built-in strokes are Kai-style font outlines: tapered, brush-shaped.  These are drawn
procedurally with OpenCV as a felt-tip pen would draw them: one constant width per stroke (3 to 7%
of a 200 px square, round caps, no taper), on paths with random jitter, ten per class of the six
default classes, dark ink on white.  Seeded, so the folder is reproducible:

    python tests/data/make_procedural_strokes.py
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

SIZE = 200
PER_CLASS = 10
OUT = Path(__file__).resolve().parent / "procedural_strokes"

# control points (x, y in [0, 1], y down) of each class's path, as a writer would move
SHAPES = {
    "j": [(0.15, 0.52), (0.5, 0.48), (0.85, 0.45)],  # 横: left to right, rising a little
    "l": [(0.2, 0.15), (0.45, 0.45), (0.85, 0.82)],  # 捺: down to the right
    "h": [(0.45, 0.12), (0.45, 0.55), (0.45, 0.85), (0.7, 0.62)],  # 竖提: down, then a flick up-right
    "s": [(0.75, 0.12), (0.6, 0.45), (0.2, 0.85)],  # 撇: down to the left, curving
    "e": [(0.15, 0.25), (0.8, 0.25), (0.45, 0.8)],  # 横撇: across, then back down-left
    "k": [(0.42, 0.38), (0.55, 0.55)],  # 点: a short dab down-right
}


def draw(points: np.ndarray, width: int) -> np.ndarray:
    img = np.full((SIZE, SIZE), 255, np.uint8)
    # a smooth path through the control points (quadratic Bezier pieces between midpoints)
    dense = [points[0]]
    for a, b, c in zip(points[:-2], points[1:-1], points[2:]):
        m0, m1 = (a + b) / 2, (b + c) / 2
        for t in np.linspace(0, 1, 20):
            dense.append((1 - t) ** 2 * m0 + 2 * (1 - t) * t * b + t**2 * m1)
    dense.append(points[-1])
    pts = np.round(np.array(dense) * SIZE).astype(np.int32)
    cv2.polylines(img, [pts], False, 0, thickness=width, lineType=cv2.LINE_AA)
    return img


def main() -> None:
    rng = np.random.default_rng(2026)
    for letter, shape in SHAPES.items():
        folder = OUT / letter
        folder.mkdir(parents=True, exist_ok=True)
        for i in range(PER_CLASS):
            pts = np.array(shape) + rng.normal(0, 0.03, (len(shape), 2))
            width = int(rng.integers(int(0.03 * SIZE), int(0.07 * SIZE) + 1))
            cv2.imwrite(str(folder / f"{i:02d}.png"), draw(np.clip(pts, 0.05, 0.95), width))


if __name__ == "__main__":
    main()
