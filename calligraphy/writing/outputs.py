"""The files a write leaves: ``waypoints.json``, ``joints.csv``, ``preview.png``, ``writing.gif``
(and a character image's ``written.png``), what goes in them (the arm's joint trajectory, each waypoint in every frame), and
the out folder they are staged beside, in a hidden folder, and moved into together, so an error
leaves no partial output."""

from __future__ import annotations

import math
import os
import shutil
import tempfile
from pathlib import Path

import cv2
import numpy as np
import torch

from calligraphy.core.checkpoint import current_umask
from calligraphy.core.images import grid_image
from calligraphy.writing.errors import WriteError, as_write_error
from calligraphy.writing.limits import DEFAULT_LIMITS
from envs import UnreachableWaypointError, WriterConfig
from envs.arm import Arm
from envs.trajectory import TimeLaw, Trajectory, stroke_trajectory

WAYPOINTS, JOINTS, PREVIEW, ANIMATION = "waypoints.json", "joints.csv", "preview.png", "writing.gif"
OUTPUTS = (WAYPOINTS, JOINTS, PREVIEW, ANIMATION)
PREVIEW_SCALE = 8  # 32 px panels become 256 px: big enough to judge a stroke by eye
PREVIEW_GAP = 16  # grey pixels between the panels
CSV_HEADER = ("t_s", "j1_rad", "j2_rad", "j3_rad", "j4_rad", "tip_x_m", "tip_y_m", "tip_z_m", "pen")


# ---- the arm's trajectory (envs/trajectory.py) -----------------------------------------------------
def joint_trajectory(
    waypoints: np.ndarray,
    writer_cfg: WriterConfig,
    control_rate_hz: float = 100.0,
    speed_m_s: float = 0.04,
    duration_s: float | None = None,
    profile: str = "minimum_jerk",
    max_samples: int = DEFAULT_LIMITS.max_samples,
) -> Trajectory:
    """(N, 3) waypoints in action space -> joint angles sampled at the control rate (pen down
    throughout), at most ``max_samples`` of them; ``envs.trajectory.stroke_trajectory`` with its errors
    as ``WriteError``."""
    law = TimeLaw(control_rate_hz, speed_m_s, duration_s, profile, max_samples)
    return as_write_error(stroke_trajectory, waypoints, writer_cfg, law)


# ---- the outputs ---------------------------------------------------------------------------------
def original_panel(gray: np.ndarray, ink_dark: bool, side_px: int) -> torch.Tensor:
    """The image as given, as soft ink on a square (letterboxed, not stretched), at full detail."""
    ink = (255.0 - gray if ink_dark else gray.astype(np.float64)) / 255.0
    h, w = ink.shape
    side = max(h, w)
    square = np.zeros((side, side), np.float32)
    square[(side - h) // 2 : (side - h) // 2 + h, (side - w) // 2 : (side - w) // 2 + w] = ink
    interp = cv2.INTER_AREA if side > side_px else cv2.INTER_LINEAR
    return torch.from_numpy(cv2.resize(square, (side_px, side_px), interpolation=interp))


def preview_png(gray: np.ndarray, ink_dark: bool, target: np.ndarray, written: np.ndarray) -> bytes:
    """original | target | written, each PREVIEW_SCALE x the network's resolution (pixels kept square)."""
    side = target.shape[-1] * PREVIEW_SCALE
    blow_up = lambda a: torch.from_numpy(a).repeat_interleave(PREVIEW_SCALE, 0).repeat_interleave(PREVIEW_SCALE, 1)  # noqa: E731
    panels = torch.stack([original_panel(gray, ink_dark, side), blow_up(target), blow_up(written)])[:, None]
    ok, png = cv2.imencode(".png", grid_image([panels], scale=1, gap=PREVIEW_GAP))
    if not ok:
        raise WriteError("could not encode the preview PNG")
    return png.tobytes()


def preview_size(resolution: int) -> tuple[int, int]:
    """(height, width) of preview.png."""
    side = resolution * PREVIEW_SCALE
    return side + 2 * PREVIEW_GAP, 3 * side + 4 * PREVIEW_GAP


def joints_csv(traj: Trajectory) -> bytes:
    """One row per control period; ``pen`` is 1 while the brush touches the paper, 0 in the air."""
    lines = [",".join(CSV_HEADER)]
    for t, q, p, pen in zip(traj.t, traj.joints, traj.tip, traj.pen):
        lines.append(",".join([f"{t:.6f}", *(f"{v:.9f}" for v in q), *(f"{v:.9f}" for v in p), str(int(pen))]))
    return ("\n".join(lines) + "\n").encode()


def waypoint_records(waypoints: np.ndarray, writer_cfg: WriterConfig) -> list[dict]:
    b = writer_cfg.board
    uvz = torch.from_numpy(waypoints).double()
    base = b.to_base(uvz)
    arm = Arm(writer_cfg.geometry, b, on_unreachable=writer_cfg.on_unreachable)
    try:
        joints, _ = arm.joints_for(uvz[None])
    except UnreachableWaypointError as e:
        raise WriteError(f"the robot cannot write this stroke: {e}") from None
    joints = joints[0]
    j4 = math.radians(writer_cfg.geometry.j4)
    return [
        {
            "normalized": [round(float(v), 6) for v in w],
            "board_m": [
                round(float(w[0]) * b.side, 6),
                round(float(w[1]) * b.side, 6),
                round(float(w[2]) * b.press_max, 6),
            ],
            "base_m": [round(float(v), 6) for v in p],
            "joints_rad": [round(float(v), 6) for v in q] + [round(j4, 6)],
        }
        for w, p, q in zip(waypoints, base, joints)
    ]


FRAMES = {
    "normalized": "the actor's action: x right, y down on the writing area (as the camera sees it), z press depth, all in [0, 1]",
    "board_m": "metres on the writing area from its top-left corner (x right, y down) and press depth below the surface",
    "base_m": "metres in the arm's base frame (x forward, y left, z up; the board surface at z = 0)",
    "joints_rad": "j1..j3 from closed-form inverse kinematics (elbow up), j4 the fixed wrist; radians",
}


def trajectory_summary(traj: Trajectory, control_rate_hz: float, profile: str, csv: bool = True) -> dict:
    """The keys that open waypoints.json's ``trajectory``, a stroke's or a character's: joints.csv's samples and
    length (``file`` null where format= leaves joints.csv out)."""
    return {
        "file": JOINTS if csv else None,
        "control_rate_hz": float(control_rate_hz),
        "samples": len(traj.t),
        "duration_s": round(traj.duration_s, 6),
        "path_length_m": round(traj.path_length_m, 6),
        "profile": profile,
    }


def publish(out_dir: Path, files: dict[str, bytes]) -> None:
    """``stage_and_publish``, a folder that cannot be written as a WriteError naming it."""
    try:
        stage_and_publish(out_dir, files)
    except OSError as e:
        raise WriteError(f"out: could not write to {out_dir}: {e}") from None


def stage_and_publish(out_dir: Path, files: dict[str, bytes]) -> None:
    """Write every file to a hidden folder beside ``out_dir``, then move them in: all or nothing."""
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.", suffix=".tmp", dir=out_dir.parent))
    try:
        os.chmod(tmp, 0o777 & ~current_umask())  # mkdtemp makes it private; the published folder should not be
        for name, data in files.items():
            with open(tmp / name, "wb") as f:
                f.write(data)
                f.flush()
                os.fsync(f.fileno())
        if not out_dir.exists():
            os.rename(tmp, out_dir)  # one atomic step: the folder appears with all its files
            return
        for name in files:  # an existing folder: each file replaced whole (os.replace is atomic)
            os.replace(tmp / name, out_dir / name)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)


def stroke_out_dir(image_path: Path, out_dir: str | Path | None) -> Path:
    """The out folder asked for, or ``<image folder>/<image stem>_write/``; a WriteError where a file is in its place."""
    out_dir = Path(out_dir) if out_dir is not None else image_path.parent / f"{image_path.stem}_write"
    if out_dir.exists() and not out_dir.is_dir():
        raise WriteError(f"out: {out_dir} exists and is not a folder")
    return out_dir
