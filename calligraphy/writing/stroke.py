"""Write a given stroke image with a trained run: image -> actor -> waypoints -> arm trajectory.

``write_stroke(run_dir, image_path, stroke=...)`` reads a user's PNG exactly as a user data folder
(``calligraphy.data.load_image_folder``) would, runs the run's trained policy on it, has the
simulated robot write the result, and saves four files in one out folder:

* ``waypoints.json``: the class, the waypoints in action space [0, 1], on the writing area (m), in
  the arm's base frame (m) with their joint angles, the run's provenance, the IoU of target and
  written stroke, and the time law of the trajectory;
* ``joints.csv``: the commanded joint angles (radians) at the control rate, with the brush tip that
  forward kinematics puts there (metres, base frame) and the pen state (1 on the paper), every sample
  checked against the joint limits and the arm's maximum joint speed (``envs/trajectory.py``);
* ``preview.png``: original | preprocessed target | what the simulated robot wrote, upscaled;
* ``writing.gif``: the brush writing it along the trajectory (as a character's, calligraphy/writing/animation.py).

Every input is checked before anything touches the disk, the outputs are staged in a hidden
temporary folder beside the out folder and moved into place only once all of them are written, so
an error (``WriteError``) leaves no partial output.  ``write.py`` is the command-line front end.
Whole characters (``write_character``, ``write_text``) are in ``calligraphy/writing/character_writer.py``.
"""

from __future__ import annotations

import functools
import json
from pathlib import Path

import numpy as np
import torch

from calligraphy.config.export import ExportConfig
from calligraphy.data import STROKE_TYPES
from calligraphy.writing.animation import gif_bytes, writing_frames
from calligraphy.writing.errors import WriteError, check_number, check_settings
from calligraphy.writing.exports.formats import Exports, export_files, export_record
from calligraphy.writing.exports.source import ExportSource
from calligraphy.writing.image_input import read_stroke_image
from calligraphy.writing.limits import DEFAULT_LIMITS, WriteLimits
from calligraphy.writing.outputs import (
    ANIMATION,
    FRAMES,
    PREVIEW,
    PREVIEW_SCALE,
    WAYPOINTS,
    joint_trajectory,
    preview_png,
    publish,
    stroke_out_dir,
    trajectory_summary,
    waypoint_records,
)
from calligraphy.writing.refusal import trained_writer_waypoints
from calligraphy.writing.sources import fit_source, policy_source
from envs import RobotWriter, UnreachableWaypointError
from envs.trajectory import TimeLaw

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
    formats="csv",
    export: ExportConfig | None = None,
    limits: WriteLimits = DEFAULT_LIMITS,
    gif_fps: float = 20.0,
    waypoints: int | None = None,
) -> dict:
    """Write the stroke in ``image_path`` with the run in ``run_dir``; returns a summary (paths, class, IoU).

    ``method="fit"`` needs no run: the waypoints are fitted to the image by gradient descent through
    the differentiable writer (``calligraphy.fit``) with the default robot and data settings
    (``fit_config``: a ``calligraphy.fit.FitConfig``), ``waypoints`` a stroke (None: ``RUNLESS_WAYPOINTS``).
    ``out_dir`` defaults to ``<image folder>/<image stem>_write/`` (an earlier write's files replaced).  ``formats``:
    the trajectory's files as ``format=`` takes them (``"csv,svg,gcode,ros2"``, ``calligraphy.writing.exports``),
    with ``export``'s settings (None: the defaults).  Any input it cannot use, or that asks for more than
    ``limits`` allow (calligraphy/writing/limits.py): ``WriteError``, nothing written.
    """
    exports = stroke_request(method, formats, export)
    image_path = Path(image_path)
    out_dir = stroke_out_dir(image_path, out_dir)
    control_rate_hz, speed_m_s, duration_s = check_settings(control_rate_hz, speed_m_s, duration_s, profile, invert)
    gif_fps = check_number("gif_fps", gif_fps)
    gray = read_stroke_image(image_path, limits)  # before the (slower) run: a typo in the path fails at once
    actions, writer_cfg, target, ink_dark, label, letter, run_record, data_norm = stroke_source(
        method, fit_config, limits, waypoints
    )(run_dir, gray, image_path, stroke, invert, device)
    written = robot_writes(actions, writer_cfg, seed)
    written_img = written.image[0, 0].float().cpu().numpy()
    waypoints = actions[0].double().cpu().numpy().reshape(writer_cfg.n_waypoints, 3)
    law = TimeLaw(control_rate_hz, speed_m_s, duration_s, profile, limits.max_samples)
    traj = joint_trajectory(waypoints, writer_cfg, control_rate_hz, speed_m_s, duration_s, profile, limits.max_samples)
    frames = writing_frames(traj, writer_cfg, fps=gif_fps)  # writing.gif's, and writing.mp4's where asked
    source = ExportSource(traj, writer_cfg, (letter,), image_path.stem, law, frames, gif_fps)
    exported, warnings = export_files(exports, source)
    image = image_record(image_path, ink_dark, writer_cfg.resolution, data_norm)
    images = (target, written_img, written)
    record = stroke_record(
        method, (letter, label), waypoints, writer_cfg, seed, images, traj, law, exports, run_record, image, gif_fps
    )
    files = {
        WAYPOINTS: json.dumps(record, indent=1, ensure_ascii=False).encode(),
        **exported,  # joints.csv where it was, by default
        PREVIEW: preview_png(gray, ink_dark, target, written_img),
        ANIMATION: gif_bytes(frames, gif_fps),
    }
    publish(out_dir, files)
    return summary(out_dir, list(files), record, run_record.get("warning"), warnings)


def stroke_record(
    method, stroke_class, waypoints, writer_cfg, seed, images, traj, law, exports, run_record, image, fps
):
    """A stroke's waypoints.json: ``stroke_class`` (letter, label), ``images`` (the target, the written
    image, the robot's ``Written``), ``image`` the input image's record, ``fps`` the animation's."""
    target, written_img, written = images
    return {
        "class": class_record(*stroke_class),
        "waypoints": waypoint_records(waypoints, writer_cfg),
        "frames": FRAMES,
        "written": written_record(target, written_img, bool(written.flagged.any()), traj, writer_cfg, seed),
        "trajectory": trajectory_record(traj, law.control_rate_hz, law.profile, writer_cfg, "csv" in exports.formats),
        "image": image,
        "method": method,
        "run": run_record,
        "preview": f"{PREVIEW}: original | preprocessed target | written (x{PREVIEW_SCALE})",
        "animation": f"{ANIMATION}: the brush along the trajectory, {fps:g} frames per second of arm time",
        "exports": export_record(exports.formats),
    }


def stroke_source(method: str, fit_config, limits: WriteLimits, waypoints: int | None = None):
    """Where the waypoints come from: the writer's policy, or the fit to the image itself (``waypoints``
    a stroke, None: ``RUNLESS_WAYPOINTS``)."""
    if method == "policy":
        if waypoints is not None:
            raise WriteError(trained_writer_waypoints(f"waypoints={waypoints}", "waypoints="))
        return functools.partial(policy_source, limits=limits)
    return functools.partial(fit_source, fit_config=fit_config, waypoints=waypoints, limits=limits)


def stroke_request(method: str, formats, export: ExportConfig | None) -> Exports:
    """The method and the formats asked for a stroke, checked; the exports."""
    if method not in METHODS:
        raise WriteError(f"unknown method {method!r}; expected one of {METHODS}")
    return Exports.asked(formats, export)


def robot_writes(actions: torch.Tensor, writer_cfg, seed: int):
    """The simulated robot's ``Written`` for ``actions``; an unreachable stroke as a WriteError."""
    try:
        return RobotWriter(writer_cfg, seed=seed).write(
            actions, torch.Generator(device=actions.device).manual_seed(seed)
        )
    except UnreachableWaypointError as e:
        raise WriteError(f"the robot cannot write this stroke: {e}") from None


def class_record(letter: str | None, label: int | None) -> dict | None:
    """waypoints.json's ``class``: the stroke type written, None for an unconditional model's stroke."""
    if letter is None:
        return None
    info = STROKE_TYPES[letter]
    return {"letter": letter, "name": info.name, "english": info.english, "label": label}


def written_record(target, written_img, flagged: bool, traj, writer_cfg, seed: int) -> dict:
    """waypoints.json's ``written``: the IoU of target and written stroke, whether the arm was clamped."""
    inter, union = float((target * written_img).sum()), float(np.maximum(target, written_img).sum())
    return {
        "iou": round(inter / union, 4) if union else 0.0,
        "clamped": flagged or traj.clamped_samples > 0,
        "path": writer_cfg.path,
        "seed": seed,
    }


def image_record(image_path: Path, ink_dark: bool, resolution: int, normalisation: str) -> dict:
    """waypoints.json's ``image``: the file and how it was read."""
    return {
        "path": str(image_path.resolve()),
        "ink_is_dark": bool(ink_dark),
        "resolution": resolution,
        "normalisation": normalisation,
    }


def summary(out_dir: Path, files: list[str], record: dict, warning: str | None, warnings: list[str]) -> dict:
    """What write_stroke returns: the files and the gist of waypoints.json; ``warning`` is the run's
    status note, None for a finished run (or a fit, which has no run); ``warnings`` the exports'."""
    return {
        "out_dir": str(out_dir),
        "files": [str(out_dir / name) for name in files],
        "class": None if record["class"] is None else record["class"]["letter"],
        "iou": record["written"]["iou"],
        "clamped": record["written"]["clamped"],
        "samples": record["trajectory"]["samples"],
        "duration_s": record["trajectory"]["duration_s"],
        "warning": warning,
        "warnings": warnings,
    }


def trajectory_record(traj, control_rate_hz: float, profile: str, writer_cfg, csv: bool = True) -> dict:
    """waypoints.json's ``trajectory``: the time law and what joints.csv holds (``csv``: whether it is written)."""
    speeds = traj.joint_speeds if len(traj.t) > 1 else np.zeros((1, 4))
    return {
        **trajectory_summary(traj, control_rate_hz, profile, csv),
        "mean_speed_m_s": round(traj.path_length_m / traj.duration_s, 6),
        "max_joint_speed_rad_s": [round(float(v), 4) for v in speeds.max(axis=0)],
        "pen": "joints.csv's pen column: 1 while the brush touches the paper (all of a single stroke)",
        "clamped_samples": traj.clamped_samples,
        "interpolation": writer_cfg.interpolation,
    }
