"""What every export reads: the written trajectory, and each stroke as the brush touched the paper.

A stroke on the board is its trajectory's pen-down samples (the press into the paper, the stroke,
the rise out of it: ``envs.trajectory``), where forward kinematics put the brush tip, in the writing
area's frame: u right and v down in [0, 1] (as the camera sees it, image "up" away from the robot),
z the press depth as a fraction of ``board.press_max``.  Millimetres are ``u * board.side``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from calligraphy.writing.errors import WriteError
from envs.trajectory import PEN_DOWN, TimeLaw, Trajectory
from envs.writer import WriterConfig

__all__ = ["BoardStroke", "ExportSource", "board_strokes"]

MM = 1000.0


@dataclass(frozen=True)
class ExportSource:
    """A write's trajectory and what describes it, for the exports."""

    traj: Trajectory
    writer: WriterConfig
    types: tuple[str | None, ...]  # each stroke's cnchar letter, in order (None: an unconditional model's)
    name: str  # the character (or the stroke image's name), for titles and comments
    law: TimeLaw
    frames: list[np.ndarray] | None = None  # the animation's RGB frames (a character's), at ``fps``
    fps: float = 20.0


@dataclass(frozen=True)
class BoardStroke:
    """One stroke's pen-down samples on the board, in order."""

    order: int  # from 1
    type: str | None
    t: np.ndarray  # (n,) seconds of the trajectory
    uvz: np.ndarray  # (n, 3): u, v in the writing area, z >= 0 the press as a fraction of press_max
    side_mm: float
    press_max_mm: float

    @property
    def xy_mm(self) -> np.ndarray:
        """(n, 2) millimetres from the writing area's top-left corner, x right, y down."""
        return self.uvz[:, :2] * self.side_mm

    @property
    def depth_mm(self) -> np.ndarray:
        """(n,) press depth below the paper's surface."""
        return self.uvz[:, 2] * self.press_max_mm

    def width_mm(self, writer: WriterConfig) -> np.ndarray:
        """(n,) the brush's width (twice its radius) at each sample, by the brush's width law."""
        return 2.0 * writer.brush.radius(torch.from_numpy(self.uvz[:, 2])).numpy() * self.side_mm


def board_strokes(written: ExportSource) -> list[BoardStroke]:
    """The strokes of ``written`` in order, each its run of pen-down samples."""
    traj, board = written.traj, written.writer.board
    uvz = board.from_base(torch.from_numpy(traj.tip)).numpy()
    uvz[:, 2] = np.clip(uvz[:, 2], 0.0, None)  # on the paper: a surface sample's float noise is no lift
    down = traj.pen == PEN_DOWN
    order = list(dict.fromkeys(int(k) for k in traj.stroke[down]))
    if len(order) != len(written.types):
        raise WriteError(
            f"the trajectory writes {len(order)} strokes, but {len(written.types)} stroke types were given"
        )
    strokes = []
    for i, k in enumerate(order):
        idx = np.flatnonzero(down & (traj.stroke == k))
        strokes.append(
            BoardStroke(i + 1, written.types[i], traj.t[idx], uvz[idx], board.side * MM, board.press_max * MM)
        )
    return strokes
