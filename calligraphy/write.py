"""Write a given stroke image with a trained run: image -> actor -> waypoints -> arm trajectory.

``write_stroke(run_dir, image_path, stroke=...)`` reads a user's PNG exactly as a user data folder
(``calligraphy.data.load_image_folder``) would, runs the run's trained policy on it, has the
simulated robot write the result, and saves three files in one out folder:

* ``waypoints.json``: the class, the waypoints in action space [0, 1], on the writing area (m), in
  the arm's base frame (m) with their joint angles, the run's provenance, the IoU of target and
  written stroke, and the time law of the trajectory;
* ``joints.csv``: the commanded joint angles (radians) at the control rate, with the brush tip that
  forward kinematics puts there (metres, base frame) and the pen state (1 on the paper), every sample
  checked against the joint limits and the arm's maximum joint speed (``envs/trajectory.py``);
* ``preview.png``: original | preprocessed target | what the simulated robot wrote, upscaled.

Every input is checked before anything touches the disk, the outputs are staged in a hidden
temporary folder beside the out folder and moved into place only once all of them are written, so
an error (``WriteError``) leaves no partial output.  ``write.py`` is the command-line front end.
Whole characters (``write_character``, ``write_text``) are in ``calligraphy/character_writer.py``.
"""

from __future__ import annotations

import functools
import json
import math
import os
import shutil
import tempfile
from dataclasses import asdict
from pathlib import Path

import cv2
import numpy as np
import torch

from envs import RobotWriter, UnreachableWaypointError, WriterConfig
from envs.arm import Arm
from envs.preprocess import binarize, preprocess_image
from envs.trajectory import PROFILES, JointSpeedError, TimeLaw, Trajectory, TrajectoryTooLongError, stroke_trajectory
from envs.writer import check_action

from .data import STROKE_TYPES, resolve_classes
# the folder loader's suffixes and its data-set-normalisation -> preprocess_image mapping, so a PNG
# given here is treated exactly as the same PNG in a user data folder
from .data.folder import PREPROCESS_NORMALISATION
from .image_file import ImageFileError, check_image_file
from .show import grid_image

__all__ = ["OUTPUTS", "PROFILES", "Trajectory", "WriteError", "joint_trajectory", "preview_size", "read_stroke_image", "write_character", "write_stroke", "write_text"]

WAYPOINTS, JOINTS, PREVIEW = "waypoints.json", "joints.csv", "preview.png"
OUTPUTS = (WAYPOINTS, JOINTS, PREVIEW)
PREVIEW_SCALE = 8  # 32 px panels become 256 px: big enough to judge a stroke by eye
PREVIEW_GAP = 16  # grey pixels between the panels
# what a stroke image must hold: smaller images, or less ink (a speck of dust, which crop
# normalisation would blow up into a block), make no stroke
MIN_SIDE_PX = 16
MIN_INK_PX = 16
MIN_INK_FRACTION = 5e-4  # of the image's pixels: 8,000 of a 4000x4000 scan
CSV_HEADER = ("t_s", "j1_rad", "j2_rad", "j3_rad", "j4_rad", "tip_x_m", "tip_y_m", "tip_z_m", "pen")


class WriteError(RuntimeError):
    """A stroke that cannot be written (bad image, bad run folder, unknown class...), for the user."""


# ---- the image -----------------------------------------------------------------------------------
def read_stroke_image(path: str | Path) -> np.ndarray:
    """The image file -> HxW uint8 grey, as the folder loader reads it (plus transparency on white)."""
    try:
        path = check_image_file(path)
    except ImageFileError as e:
        raise WriteError(str(e)) from None
    gray = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    if gray is None or gray.size == 0:
        raise WriteError(f"image {path} is not a readable image (OpenCV cannot decode it: corrupt, or not a {path.suffix} file)")
    raw = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if raw is not None and raw.ndim == 3 and raw.shape[2] == 4:
        # a drawing tool's transparent background is usually black with alpha 0: put it on white
        # paper, or the whole background would read as ink
        alpha = raw[..., 3].astype(np.float64) / np.iinfo(raw.dtype).max
        if alpha.min() < 1.0:
            gray = np.clip(alpha * gray + (1.0 - alpha) * 255.0 + 0.5, 0, 255).astype(np.uint8)
    return gray


def detect_ink_is_dark(gray: np.ndarray) -> bool:
    """Dark ink on light paper, or the reverse: the border of a stroke image is mostly paper."""
    ring = np.concatenate([gray[0], gray[-1], gray[:, 0], gray[:, -1]])
    level, _ = cv2.threshold(gray, 0, 255, cv2.THRESH_BINARY | cv2.THRESH_OTSU)
    return float(np.median(ring)) > level


def preprocess_stroke(gray: np.ndarray, data_cfg: dict, resolution: int, invert="auto", where="image") -> tuple[np.ndarray, bool]:
    """Grey image -> ((R, R) float32 target in {0, 1}, 1 = ink; whether the ink was dark)."""
    if min(gray.shape[:2]) < MIN_SIDE_PX:
        raise WriteError(f"{where} is {gray.shape[1]}x{gray.shape[0]} px: too small for a stroke (each side must be >= {MIN_SIDE_PX} px)")
    if int(gray.max()) == int(gray.min()):
        raise WriteError(f"{where} is one flat grey level ({int(gray.min())}): no stroke in it (empty image)")
    if invert == "auto":
        ink_dark = detect_ink_is_dark(gray)
    elif isinstance(invert, bool):
        ink_dark = not invert  # invert=true: light ink on dark paper
    else:
        raise WriteError(f"invert must be auto, true or false, got {invert!r}")
    ink = binarize(gray, ink_is_dark=ink_dark)
    if not ink.any():
        raise WriteError(f"{where} holds no ink after binarisation (empty image)")
    if ink.all():
        raise WriteError(f"{where} is ink everywhere after binarisation (no paper: empty image; wrong invert?)")
    need = max(MIN_INK_PX, int(math.ceil(MIN_INK_FRACTION * ink.size)))
    if int(ink.sum()) < need:
        raise WriteError(f"{where} holds {int(ink.sum())} ink pixels after binarisation, less than a stroke's minimum of {need} "
                         f"(>= {MIN_INK_PX} px and >= {MIN_INK_FRACTION:.2%} of the image): dust or noise, no stroke")
    norm = data_cfg["normalisation"]
    target = preprocess_image(gray, size=resolution, normalisation=PREPROCESS_NORMALISATION[norm], margin=data_cfg["margin"], ink_is_dark=ink_dark)
    if not target.any():
        raise WriteError(f"{where}: the ink is too small to survive the resize to {resolution}x{resolution} (empty image)")
    if target.all():
        raise WriteError(f"{where} is ink everywhere at {resolution}x{resolution} (no paper left: empty image)")
    return target.astype(np.float32), ink_dark


# ---- the run -------------------------------------------------------------------------------------
def load_run(run_dir: str | Path, device: str = "cpu"):
    """A run folder (or its checkpoint.pt) -> its Policy (calligraphy/policy.py), every failure as a WriteError naming it."""
    from .policy import load_policy
    from .runfolder import CHECKPOINT, CONFIG, RunFolderError, check_run_folder

    try:
        run_dir = check_run_folder(run_dir, need=(CONFIG, CHECKPOINT))
        policy = load_policy(run_dir, device)
    except RunFolderError as e:
        raise WriteError(f"checkpoint: {e}") from None
    return policy, run_dir


def class_label(policy, stroke) -> tuple[int, str | None]:
    """The label index the policy wants and the class letter (None for an unconditional model)."""
    letters = policy.classes
    listing = ", ".join(f"{c} ({STROKE_TYPES[c].name})" for c in letters)
    conditional = policy.conditional
    if stroke is None:
        if len(letters) == 1:
            return 0, letters[0]
        if conditional:
            raise WriteError(f"this model writes {len(letters)} stroke classes: say which with stroke=<class>, one of {listing}")
        return 0, None  # the networks ignore the label
    try:
        (letter,) = resolve_classes([str(stroke)])
    except ValueError:
        raise WriteError(f"unknown stroke class {stroke!r}; this model writes {listing}") from None
    if letter not in letters:
        raise WriteError(f"stroke class {stroke!r} ({letter}) is not one this model was trained on; it writes {listing}")
    return letters.index(letter), letter


# ---- the arm's trajectory (envs/trajectory.py) -----------------------------------------------------
def joint_trajectory(waypoints: np.ndarray, writer_cfg: WriterConfig, control_rate_hz: float = 100.0,
                     speed_m_s: float = 0.04, duration_s: float | None = None, profile: str = "minimum_jerk") -> Trajectory:
    """(N, 3) waypoints in action space -> joint angles sampled at the control rate (pen down
    throughout); ``envs.trajectory.stroke_trajectory`` with its errors as ``WriteError``."""
    return as_write_error(stroke_trajectory, waypoints, writer_cfg, TimeLaw(control_rate_hz, speed_m_s, duration_s, profile))


def as_write_error(make, *args):
    """Run a trajectory builder; a stroke the arm cannot follow becomes a ``WriteError`` for the user."""
    try:
        return make(*args)
    except (UnreachableWaypointError, JointSpeedError, TrajectoryTooLongError) as e:
        raise WriteError(str(e)) from None


# ---- the outputs ---------------------------------------------------------------------------------
def _original_panel(gray: np.ndarray, ink_dark: bool, side_px: int) -> torch.Tensor:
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
    panels = torch.stack([_original_panel(gray, ink_dark, side), blow_up(target), blow_up(written)])[:, None]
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


def _waypoint_records(waypoints: np.ndarray, writer_cfg: WriterConfig) -> list[dict]:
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
            "board_m": [round(float(w[0]) * b.side, 6), round(float(w[1]) * b.side, 6), round(float(w[2]) * b.press_max, 6)],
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


def _stage_and_publish(out_dir: Path, files: dict[str, bytes]) -> None:
    """Write every file to a hidden folder beside ``out_dir``, then move them in: all or nothing."""
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.", suffix=".tmp", dir=out_dir.parent))
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o777 & ~umask)  # mkdtemp makes it private; the published folder should not be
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


def default_out_dir(image_path: Path) -> Path:
    return image_path.parent / f"{image_path.stem}_write"


def _number(name: str, value, allow_none: bool = False) -> float | None:
    if value is None and allow_none:
        return None
    try:
        number = float(value)
    except (TypeError, ValueError):
        number = math.nan
    if not number > 0 or math.isinf(number):
        raise WriteError(f"{name} must be a number > 0{' (or null)' if allow_none else ''}, got {value!r}")
    return number


def _check_settings(control_rate_hz, speed_m_s, duration_s, profile, invert) -> tuple[float, float, float | None]:
    rate = _number("control_rate_hz", control_rate_hz)
    duration = _number("duration_s", duration_s, allow_none=True)
    speed = _number("speed_m_s", speed_m_s) if duration is None else speed_m_s  # unused when duration is set
    if profile not in PROFILES:
        raise WriteError(f"unknown profile {profile!r}; expected one of {PROFILES}")
    if invert != "auto" and not isinstance(invert, bool):
        raise WriteError(f"invert must be auto, true or false, got {invert!r}")
    return rate, speed, duration


def _policy_source(run_dir, gray, image_path, stroke, invert, device):
    """The run's trained actor: its robot, its data preprocessing, its class label."""
    policy, run_dir = load_run(run_dir, device)
    from .factory import make_writer_config, plain
    from .runfolder import state_of, status_note

    cfg = policy.cfg
    writer_cfg = make_writer_config(cfg.robot)
    target, ink_dark = preprocess_stroke(gray, plain(cfg.data), writer_cfg.resolution, invert, where=f"image {image_path}")
    label, letter = class_label(policy, stroke)
    actions = policy(torch.from_numpy(target)[None, None], torch.tensor([label])).float()
    try:
        check_action(actions, writer_cfg.n_waypoints)
    except ValueError as e:
        raise WriteError(f"checkpoint: the policy of {run_dir} does not give {writer_cfg.n_waypoints} waypoints in [0, 1]: {e}") from None
    record = {
        "run_dir": str(run_dir.resolve()),
        "fingerprint": policy.fingerprint,
        "experiment": cfg.experiment,
        "method": cfg.algorithm.name,
        "seed": cfg.seed,
        "gan_iterations": policy.gan_iteration,
        "ac_iterations": policy.ac_iteration,
        "state": state_of(run_dir),  # finished, or how far from it (calligraphy/runfolder.py)
        "warning": status_note(run_dir),  # None for a finished run
    }
    return actions, writer_cfg, target, ink_dark, label, letter, record, cfg.data.normalisation


def _fit_source(run_dir, gray, image_path, stroke, invert, device, fit_config=None):
    """Waypoints fitted to the image itself (no run): the default robot and data preprocessing."""
    from .factory import make_device
    from .fit import FitConfig, fit_strokes

    if run_dir is not None:
        raise WriteError("method=fit uses no checkpoint: leave checkpoint= out (or use method=policy)")
    try:
        dev = make_device(device)
    except (ValueError, RuntimeError) as e:
        raise WriteError(f"device: {e}") from None
    writer_cfg, data_cfg = WriterConfig(), {"normalisation": "crop", "margin": 0.125}
    target, ink_dark = preprocess_stroke(gray, data_cfg, writer_cfg.resolution, invert, where=f"image {image_path}")
    letter = None
    if stroke is not None:
        try:
            (letter,) = resolve_classes([str(stroke)])
        except ValueError:
            raise WriteError(f"unknown stroke class {stroke!r}; expected one of cnchar's letters or names ({', '.join(STROKE_TYPES)})") from None
    fit_config = fit_config or FitConfig()
    fitted = fit_strokes(torch.from_numpy(target)[None, None], writer_cfg, fit_config, dev)
    record = {"fit": {"iou": round(float(fitted.iou[0]), 4), "start_iou": round(float(fitted.start_iou[0]), 4), **asdict(fit_config)}}
    return fitted.actions.to(dev), writer_cfg, target, ink_dark, None, letter, record, data_cfg["normalisation"]


METHODS = ("policy", "fit")


def write_stroke(
    run_dir: str | Path | None,
    image_path: str | Path,
    stroke: str | None = None,
    out_dir: str | Path | None = None,
    control_rate_hz: float = 100.0,
    speed_m_s: float = 0.04,
    duration_s: float | None = None,
    profile: str = "minimum_jerk",
    device: str = "cpu",
    invert="auto",
    seed: int = 0,
    method: str = "policy",
    fit_config=None,
) -> dict:
    """Write the stroke in ``image_path`` with the run in ``run_dir``; returns a summary (paths, class, IoU).

    ``method="fit"`` needs no run: the waypoints are fitted to the image by gradient descent through
    the differentiable writer (``calligraphy.fit``), with the default robot and data settings
    (``fit_config``: a ``calligraphy.fit.FitConfig``, default its defaults).

    ``out_dir`` defaults to ``<image folder>/<image stem>_write/``; files of an earlier write there
    are replaced.  Raises ``WriteError`` (and writes nothing) for any input it cannot use.
    """
    image_path = Path(image_path)
    out_dir = Path(out_dir) if out_dir is not None else default_out_dir(image_path)
    if out_dir.exists() and not out_dir.is_dir():
        raise WriteError(f"out: {out_dir} exists and is not a folder")
    control_rate_hz, speed_m_s, duration_s = _check_settings(control_rate_hz, speed_m_s, duration_s, profile, invert)
    if method not in METHODS:
        raise WriteError(f"unknown method {method!r}; expected one of {METHODS}")
    gray = read_stroke_image(image_path)  # before the (slower) run: a typo in the path fails at once
    source = _policy_source if method == "policy" else functools.partial(_fit_source, fit_config=fit_config)
    actions, writer_cfg, target, ink_dark, label, letter, run_record, data_norm = source(run_dir, gray, image_path, stroke, invert, device)
    try:
        written = RobotWriter(writer_cfg, seed=seed).write(actions, torch.Generator(device=actions.device).manual_seed(seed))
    except UnreachableWaypointError as e:
        raise WriteError(f"the robot cannot write this stroke: {e}") from None
    written_img = written.image[0, 0].float().cpu().numpy()
    waypoints = actions[0].double().cpu().numpy().reshape(writer_cfg.n_waypoints, 3)
    traj = joint_trajectory(waypoints, writer_cfg, control_rate_hz, speed_m_s, duration_s, profile)

    inter, union = float((target * written_img).sum()), float(np.maximum(target, written_img).sum())
    speeds = traj.joint_speeds if len(traj.t) > 1 else np.zeros((1, 4))
    info = STROKE_TYPES[letter] if letter is not None else None
    record = {
        "class": None if info is None else {"letter": letter, "name": info.name, "english": info.english, "label": label},
        "waypoints": _waypoint_records(waypoints, writer_cfg),
        "frames": FRAMES,
        "written": {
            "iou": round(inter / union, 4) if union else 0.0,
            "clamped": bool(written.flagged.any()) or traj.clamped_samples > 0,
            "path": writer_cfg.path,
            "seed": seed,
        },
        "trajectory": {
            "file": JOINTS,
            "control_rate_hz": float(control_rate_hz),
            "samples": len(traj.t),
            "duration_s": round(traj.duration_s, 6),
            "path_length_m": round(traj.path_length_m, 6),
            "profile": profile,
            "mean_speed_m_s": round(traj.path_length_m / traj.duration_s, 6),
            "max_joint_speed_rad_s": [round(float(v), 4) for v in speeds.max(axis=0)],
            "pen": "joints.csv's pen column: 1 while the brush touches the paper (all of a single stroke)",
            "clamped_samples": traj.clamped_samples,
            "interpolation": writer_cfg.interpolation,
        },
        "image": {"path": str(image_path.resolve()), "ink_is_dark": bool(ink_dark), "resolution": writer_cfg.resolution,
                  "normalisation": data_norm},
        "method": method,
        "run": run_record,
        "preview": f"{PREVIEW}: original | preprocessed target | written (x{PREVIEW_SCALE})",
    }
    files = {
        WAYPOINTS: json.dumps(record, indent=1, ensure_ascii=False).encode(),
        JOINTS: joints_csv(traj),
        PREVIEW: preview_png(gray, ink_dark, target, written_img),
    }
    try:
        _stage_and_publish(out_dir, files)
    except OSError as e:
        raise WriteError(f"out: could not write to {out_dir}: {e}") from None
    return {
        "out_dir": str(out_dir),
        "files": [str(out_dir / name) for name in OUTPUTS],
        "class": letter,
        "iou": record["written"]["iou"],
        "clamped": record["written"]["clamped"],
        "samples": len(traj.t),
        "duration_s": record["trajectory"]["duration_s"],
        "warning": run_record.get("warning"),  # None for a finished run (or a fit, which has no run)
    }


def __getattr__(name):
    # whole characters live in calligraphy/character_writer.py, which builds on this module's pieces
    if name in ("write_character", "write_text"):
        from . import character_writer

        return getattr(character_writer, name)
    raise AttributeError(name)
