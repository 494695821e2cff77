"""An animated GIF of the brush writing along an arm trajectory (Pillow, already a dependency).

The ink of each frame is the brush's own (``envs.brush.render``) along the trajectory's pen-down
samples where forward kinematics put the tip, added frame by frame, so the animation shows what
the arm does: strokes in order, the brush lifting and travelling between them (a ring in the air,
a dot on the paper).
"""

from __future__ import annotations

import io

import cv2
import numpy as np
import torch
from PIL import Image

from envs.brush import render
from envs.trajectory import PEN_DOWN, Trajectory
from envs.writer import WriterConfig

__all__ = ["frame_windows", "writing_gif"]

NO_INK = -10.0  # a press so far below zero that the radius is negative: the brush leaves no ink
BRUSH_DOWN, BRUSH_UP = (200, 30, 30), (40, 90, 200)  # RGB of the marker on the paper / in the air


def _windows(n: int, rate: float, fps: float) -> list[np.ndarray]:
    """Sample indices each frame adds (each window starts at the previous one's last sample)."""
    step = max(1, int(round(rate / fps)))
    ends = list(range(step, n, step)) + [n - 1] if n > 1 else [0]
    starts = [0] + ends[:-1]
    return [np.arange(a, b + 1) for a, b in zip(starts, ends)]


def frame_windows(traj: Trajectory, fps: float) -> list[np.ndarray]:
    """The samples of each of the GIF's frames: ``fps`` a second of arm time, at most one a sample."""
    return _windows(len(traj.t), 1.0 / float(np.diff(traj.t).min()) if len(traj.t) > 1 else fps, fps)


def writing_gif(
    traj: Trajectory, writer: WriterConfig, size: int = 192, fps: float = 20.0, hold_s: float = 1.0
) -> bytes:
    """The trajectory as a GIF, ``fps`` frames per second of arm time, the last frame held ``hold_s``
    (``len(frame_windows(traj, fps))`` frames, each rendered before the GIF is encoded)."""
    board = writer.board
    uvz = board.from_base(torch.from_numpy(traj.tip)).numpy()  # (S, 3): z < 0 in the air
    down = traj.pen == PEN_DOWN
    windows = frame_windows(traj, fps)
    width = max(len(w) for w in windows)
    paths = np.zeros((len(windows), width, 3))
    for f, w in enumerate(windows):
        pts = uvz[w].copy()
        on = down[w]
        if on.any():
            # samples in the air take the nearest sample on the paper: no ink from the air, no gap
            idx = np.where(on, np.arange(len(w)), -1)
            fill = np.maximum.accumulate(idx)
            first = int(np.argmax(on))
            fill[fill < 0] = first
            pts = pts[fill]
        else:
            pts[:, 2] = NO_INK
        paths[f, : len(w)] = pts
        paths[f, len(w) :] = pts[-1]
    ink = render(torch.from_numpy(paths).float(), writer.brush, size).numpy()
    ink = np.maximum.accumulate(ink, axis=0)  # each frame keeps everything written before it
    frames = []
    for f, w in enumerate(windows):
        paper = (255.0 * (1.0 - ink[f])).astype(np.uint8)
        rgb = np.repeat(paper[..., None], 3, axis=2)
        u, v, z = uvz[w[-1]]
        centre = (int(round(u * size)), int(round(v * size)))
        if down[w[-1]]:
            cv2.circle(rgb, centre, max(2, size // 64), BRUSH_DOWN, -1, cv2.LINE_AA)
        else:  # the higher the brush, the larger its ring
            lift = float(-z * board.press_max)
            cv2.circle(rgb, centre, max(3, int(size * (0.01 + 0.15 * lift / board.side))), BRUSH_UP, 1, cv2.LINE_AA)
        frames.append(Image.fromarray(rgb).quantize(colors=32, method=Image.Quantize.MEDIANCUT))
    buf = io.BytesIO()
    ms = int(round(1000.0 / fps))
    durations = [ms] * (len(frames) - 1) + [ms + int(1000 * hold_s)]
    frames[0].save(
        buf, format="GIF", save_all=True, append_images=frames[1:], duration=durations, loop=0, optimize=False
    )
    return buf.getvalue()
