"""The brush writing along an arm trajectory, as frames and as an animated GIF (Pillow); writing.mp4
encodes the same frames (``calligraphy.writing.exports.video``).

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

__all__ = ["GIF_SIZE", "HOLD_S", "frame_windows", "gif_bytes", "writing_frames", "writing_gif"]

NO_INK = -10.0  # a press so far below zero that the radius is negative: the brush leaves no ink
BRUSH_DOWN, BRUSH_UP = (200, 30, 30), (40, 90, 200)  # RGB of the marker on the paper / in the air
GIF_SIZE = 192  # pixels a side: 3.2 px a millimetre of the 0.06 m writing area
HOLD_S = 1.0  # seconds the finished character stays on screen before the animation loops


def _windows(n: int, rate: float, fps: float) -> list[np.ndarray]:
    """Sample indices each frame adds (each window starts at the previous one's last sample)."""
    step = max(1, int(round(rate / fps)))
    ends = list(range(step, n, step)) + [n - 1] if n > 1 else [0]
    starts = [0] + ends[:-1]
    return [np.arange(a, b + 1) for a, b in zip(starts, ends)]


def frame_windows(traj: Trajectory, fps: float) -> list[np.ndarray]:
    """The samples of each of the animation's frames: ``fps`` a second of arm time, at most one a sample."""
    return _windows(len(traj.t), 1.0 / float(np.diff(traj.t).min()) if len(traj.t) > 1 else fps, fps)


def writing_frames(traj: Trajectory, writer: WriterConfig, size: int = GIF_SIZE, fps: float = 20.0) -> list[np.ndarray]:
    """The trajectory as RGB frames (size, size, 3) uint8, ``fps`` frames per second of arm time
    (``len(frame_windows(traj, fps))`` of them)."""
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
        frames.append(rgb)
    return frames


def gif_bytes(frames: list[np.ndarray], fps: float = 20.0, hold_s: float = HOLD_S) -> bytes:
    """RGB frames as a looping GIF, ``fps`` frames per second, the last frame held ``hold_s``."""
    images = [Image.fromarray(f).quantize(colors=32, method=Image.Quantize.MEDIANCUT) for f in frames]
    buf = io.BytesIO()
    ms = int(round(1000.0 / fps))
    durations = [ms] * (len(images) - 1) + [ms + int(1000 * hold_s)]
    images[0].save(
        buf, format="GIF", save_all=True, append_images=images[1:], duration=durations, loop=0, optimize=False
    )
    return buf.getvalue()


def writing_gif(
    traj: Trajectory, writer: WriterConfig, size: int = GIF_SIZE, fps: float = 20.0, hold_s: float = HOLD_S
) -> bytes:
    """The trajectory as a GIF, ``fps`` frames per second of arm time, the last frame held ``hold_s``."""
    return gif_bytes(writing_frames(traj, writer, size, fps), fps, hold_s)
