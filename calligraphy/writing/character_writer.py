"""Write whole characters: strokes in order, each by a stroke method, as one arm trajectory.

``write_character(character=..., method=...)`` (or ``strokes=<folder>`` or ``strokes=<file>.svg``
for a character the data lacks) gets each stroke's waypoints in the character box from a stroke method
(``calligraphy.writing.stroke_methods``), has the simulated robot write them, joins them into one arm
trajectory (``envs.trajectory.character_trajectory``: pen lifted between strokes) and saves, in one
out folder:

* ``joints.csv``: as write_stroke's, plus ``pen`` (1 on the paper, 0 in the air);
* ``waypoints.json``: per stroke, in order, its type, the method that wrote it, its waypoints in
  every frame, its IoU against its reference stroke, notes (a width outside the brush's range, a
  fallback), and where it lies in the trajectory; the character's IoU; the time law;
* ``preview.png``: reference | written (each stroke its colour, numbered at its start);
* ``writing.gif``: the brush writing it along the trajectory;
* with ``formats`` beyond the default ``csv`` (or without it, no joints.csv): ``strokes.svg``,
  ``writing.gcode``, ``joint_trajectory.yaml`` (ROS 2), ``writing.mp4`` (``calligraphy.writing.exports``).

Everything is computed before anything is written; the files are staged and moved into place
together (``calligraphy.writing.outputs.stage_and_publish``), so an error leaves nothing behind.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np
import torch

from calligraphy.config.export import ExportConfig
from calligraphy.config.values import make_device, make_writer_config
from calligraphy.data import STROKE_TYPES
from calligraphy.writing.animation import frame_windows, gif_bytes, writing_frames
from calligraphy.writing.character import CharacterError, character_strokes, user_strokes
from calligraphy.writing.character_image import (
    ImageStrokes,
    character_ink,
    character_ink_is_dark,
    image_strokes,
    in_image_frame,
)
from calligraphy.writing.errors import WriteError, as_write_error, check_number, check_settings
from calligraphy.writing.exports.formats import Exports, export_files, export_record
from calligraphy.writing.exports.source import ExportSource
from calligraphy.writing.font_glyph import FontError, render_glyph
from calligraphy.writing.image_input import read_stroke_image
from calligraphy.writing.limits import DEFAULT_LIMITS, WriteLimits, check_count, check_strokes_input
from calligraphy.writing.outputs import (
    ANIMATION,
    FRAMES,
    JOINTS,
    PREVIEW,
    WAYPOINTS,
    publish,
    trajectory_summary,
    waypoint_records,
)
from calligraphy.writing.refusal import trained_writer_waypoints
from calligraphy.writing.sources import load_run, runless_robot
from calligraphy.writing.stroke_methods import STROKE_METHODS, MethodContext, make_stroke_method
from calligraphy.writing.unknown_character import UNREAD, check_ink, unknown_strokes
from envs import RobotWriter, UnreachableWaypointError, WriterConfig
from envs.trajectory import TimeLaw, Travel, character_trajectory

__all__ = ["ANIMATION", "CHARACTER_OUTPUTS", "write_character", "write_text"]

WRITTEN_IMAGE = "written.png"  # a character image's: what the robot wrote, in that image's frame
CHARACTER_OUTPUTS = (WAYPOINTS, JOINTS, PREVIEW, ANIMATION)  # with the default format=csv
DEFAULT_EXPORTS = Exports()
PANEL = 384  # preview panel side in pixels
PALETTE = [
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (214, 39, 40),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (127, 127, 127),
    (188, 189, 34),
    (23, 190, 207),
]  # RGB, one per stroke in turn


def iou(a: torch.Tensor, b: torch.Tensor) -> float:
    a, b = a >= 0.5, b >= 0.5
    union = float((a | b).sum())
    return float((a & b).sum()) / union if union else 1.0


def _label(img: np.ndarray, text: str, at: tuple[float, float], colour) -> None:
    x = int(np.clip(at[0] * PANEL, 8, PANEL - 20))
    y = int(np.clip(at[1] * PANEL, 16, PANEL - 6))
    for c, t in (((255, 255, 255), 4), (colour, 1)):  # a white halo keeps the number readable on ink
        cv2.putText(img, text, (x, y), cv2.FONT_HERSHEY_SIMPLEX, 0.55, c, t, cv2.LINE_AA)


def preview_png(reference: torch.Tensor, written: torch.Tensor, starts: np.ndarray) -> bytes:
    """reference | written: (K, R, R) stroke images each, numbered at ``starts`` (K, 2) in order."""

    def panel(strokes: torch.Tensor, coloured: bool) -> np.ndarray:
        img = np.full((PANEL, PANEL, 3), 255, np.uint8)
        big = (
            torch.nn.functional.interpolate(strokes[:, None].float(), size=(PANEL, PANEL), mode="nearest")[:, 0].numpy()
            >= 0.5
        )
        for k, mask in enumerate(big):
            img[mask] = PALETTE[k % len(PALETTE)] if coloured else (40, 40, 40)
        for k, (u, v) in enumerate(starts):
            _label(img, str(k + 1), (u, v), PALETTE[k % len(PALETTE)] if coloured else (200, 30, 30))
        return img

    gap = np.full((PANEL, 16, 3), 128, np.uint8)
    rgb = np.concatenate([panel(reference, False), gap, panel(written, True)], axis=1)
    ok, png = cv2.imencode(".png", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    if not ok:
        raise WriteError("could not encode the preview PNG")
    return png.tobytes()


def _source(character, strokes, invert):
    try:
        if (character is None) == (strokes is None):
            raise WriteError(
                "give one of character=<one character> or strokes=<folder of its stroke images, or an .svg file>"
            )
        return character_strokes(character) if strokes is None else user_strokes(strokes, invert)
    except CharacterError as e:
        raise WriteError(str(e)) from None


def written_summary(strokes, reference, stroke_ious, written, traj, plan, seed: int) -> dict:
    """waypoints.json's "written": the character's IoU (in union) and its strokes' in order, and what was clamped."""
    return {
        "iou": round(iou(strokes.amax(0), reference.amax(0)), 4),
        "stroke_iou_in_order": round(float(np.mean(stroke_ious)), 4),
        "resolution": int(reference.shape[-1]),
        "clamped": bool(written.flagged.any()) or traj.clamped_samples > 0,
        "flagged_strokes": [i + 1 for i in range(len(strokes)) if plan.notes[i]],
        "seed": seed,
    }


def compose_character(
    source,
    name: str,
    method: str,
    ctx: MethodContext,
    paper: WriterConfig,
    law: TimeLaw,
    travel: Travel,
    run_info: dict | None,
    gif_fps: float,
    seed: int,
    exports: Exports = DEFAULT_EXPORTS,
    limits: WriteLimits = DEFAULT_LIMITS,
) -> tuple[dict[str, bytes], dict]:
    """One character's files (name -> bytes) and its summary, nothing written yet."""
    try:
        plan = make_stroke_method(method, ctx).plan(source)
    except CharacterError as e:
        raise WriteError(str(e)) from None
    written = robot_writes(plan.waypoints, paper, seed, name)
    strokes = written.image[:, 0].float().cpu()
    reference = source.reference(paper.resolution)
    waypoints = plan.waypoints.double().numpy()
    traj = as_write_error(character_trajectory, list(waypoints), paper, law, travel)
    check_count(
        f"the frames of {name}'s {ANIMATION} ({traj.duration_s:.1f} s at {gif_fps:g} fps)",
        len(frame_windows(traj, gif_fps)),
        "max_gif_frames",
        limits,
    )
    stroke_ious = [iou(strokes[i], reference[i]) for i in range(len(strokes))]
    record = {
        "character": name,
        "source": source_record(source),
        "method": method,
        "strokes": stroke_records(source.types, plan, stroke_ious, stroke_spans(traj), waypoints, paper),
        "frames": {**FRAMES, "normalized": FRAMES["normalized"] + "; the writing area is the character's box"},
        "written": written_summary(strokes, reference, stroke_ious, written, traj, plan, seed),
        "trajectory": trajectory_record(traj, law, travel, paper, "csv" in exports.formats),
        "run": run_info,
        "preview": f"{PREVIEW}: reference | written, strokes numbered in order",
        "animation": f"{ANIMATION}: the brush along the trajectory, {gif_fps:g} frames per second of arm time",
        "exports": export_record(exports.formats),
    }
    frames = writing_frames(traj, paper, fps=gif_fps)
    exported, warnings = export_files(
        exports, ExportSource(traj, paper, tuple(source.types), name, law, frames, gif_fps)
    )
    files = {
        WAYPOINTS: json.dumps(record, indent=1, ensure_ascii=False).encode(),
        **exported,  # joints.csv where it was, by default
        PREVIEW: preview_png(reference, strokes, waypoints[:, 0, :2]),
        ANIMATION: gif_bytes(frames, gif_fps),
    }
    if isinstance(source, ImageStrokes):  # the written ink in the input image's own frame, to score as one likes
        files[WRITTEN_IMAGE] = png_bytes(in_image_frame((strokes.amax(0) >= 0.5).numpy(), source))
    return files, {**character_summary(record, plan), "warnings": warnings}


def source_record(source):
    """waypoints.json's ``source``: the built-in data, the user's strokes, or a character image and how
    the data's strokes sit on it (the character box in the image's pixels: the writing area)."""
    if isinstance(source, ImageStrokes):
        reg = source.registration
        return {
            "image": str(Path(source.folder).resolve()) if Path(source.folder).exists() else str(source.folder),
            "strokes": "the built-in data's decomposition, registered to the image",
            "box_px": {"x0": round(reg.box[0], 2), "y0": round(reg.box[1], 2), "side": round(reg.box[2], 2)},
            "registration_iou": round(reg.iou, 4),
            **({"recognition": source.found} if source.found is not None else {}),
            "written_image": f"{WRITTEN_IMAGE}: the written ink, dark on white, in the image's frame and size",
        }
    return "built-in data" if source.has_oracle else str(Path(source.folder).resolve())


def png_bytes(gray: np.ndarray) -> bytes:
    ok, png = cv2.imencode(".png", gray)
    if not ok:
        raise WriteError("could not encode a PNG")
    return png.tobytes()


def robot_writes(waypoints: torch.Tensor, paper: WriterConfig, seed: int, name: str):
    """The simulated robot's ``Written`` for (K, N, 3) waypoints; an unreachable one as a WriteError."""
    k, n = waypoints.shape[:2]
    try:
        return RobotWriter(paper, seed=seed).write(waypoints.reshape(k, 3 * n), torch.Generator().manual_seed(seed))
    except UnreachableWaypointError as e:
        raise WriteError(f"the robot cannot write {name}: {e}") from None


def stroke_spans(traj) -> dict[int, tuple[float, float]]:
    """Stroke index -> (start, end) in seconds of the trajectory, while the brush writes it."""
    return {seg["stroke"]: (seg["start_s"], seg["end_s"]) for seg in traj.segments if seg["kind"] == "stroke"}


def stroke_records(types, plan, stroke_ious, spans, waypoints, paper: WriterConfig) -> list[dict]:
    """waypoints.json's ``strokes``: per stroke in order its type, the method that wrote it, its IoU and waypoints."""
    return [
        {
            "order": i + 1,
            "type": {"letter": t, "name": STROKE_TYPES[t].name, "english": STROKE_TYPES[t].english},
            "by": plan.by[i],
            "notes": plan.notes[i],
            "iou": round(stroke_ious[i], 4),
            "written_s": list(spans[i]),
            "waypoints": waypoint_records(waypoints[i], paper),
        }
        for i, t in enumerate(types)
    ]


def trajectory_record(traj, law: TimeLaw, travel: Travel, paper: WriterConfig, csv: bool = True) -> dict:
    """waypoints.json's ``trajectory``: the time law, the moves in the air, what joints.csv holds (``csv``:
    whether it is written)."""
    return {
        **trajectory_summary(traj, law.control_rate_hz, law.profile, csv),
        "speed_m_s": law.speed_m_s,
        "travel": {"lift_m": travel.lift_m, "speed_m_s": travel.speed_m_s, "profile": travel.profile},
        "max_joint_speed_rad_s": [round(float(v), 4) for v in traj.joint_speeds.max(axis=0)],
        "joint_speed_limit_rad_s": round(float(np.radians(paper.geometry.max_joint_speed_deg_s)), 4),
        "clamped_samples": traj.clamped_samples,
        "pen": "joints.csv's pen column: 1 while the brush touches the paper (each stroke, with its press and rise), "
        "0 in the air (lift, travel at lift_m above the paper, lower)",
        "segments": traj.segments,
    }


def character_summary(record: dict, plan) -> dict:
    """What write_text returns for a character: the gist of its waypoints.json."""
    found = record["source"].get("recognition") if isinstance(record["source"], dict) else None
    return {
        "character": record["character"],
        **({"recognition": found} if found is not None else {}),
        "method": record["method"],
        "strokes": len(plan.waypoints),
        "iou": record["written"]["iou"],
        "stroke_iou_in_order": record["written"]["stroke_iou_in_order"],
        "flagged_strokes": record["written"]["flagged_strokes"],
        "written_by": {m: plan.by.count(m) for m in sorted(set(plan.by))},
        "samples": record["trajectory"]["samples"],
        "duration_s": record["trajectory"]["duration_s"],
    }


def _context(method, checkpoint, device, fallback, limits: WriteLimits = DEFAULT_LIMITS, waypoints=None):
    """The method's context: the default robot writing ``waypoints`` a stroke without a run, the run's robot with one."""
    if method not in STROKE_METHODS:
        raise WriteError(f"unknown method {method!r}; expected one of {', '.join(STROKE_METHODS)}")
    if checkpoint is None:
        try:
            dev = str(make_device(device))
        except (ValueError, RuntimeError) as e:
            raise WriteError(f"device: {e}") from None
        return MethodContext(runless_robot(waypoints, limits), None, fallback, device=dev), None
    if waypoints is not None:
        raise WriteError(trained_writer_waypoints(f"waypoints={waypoints}", "waypoints="))
    policy, run_info = load_run(checkpoint, device, limits)
    cfg = policy.cfg
    return MethodContext(make_writer_config(cfg.robot), policy, fallback, device=str(policy.device)), run_info


def time_law(control_rate_hz, speed_m_s, duration_s, profile, invert, max_samples: int) -> TimeLaw:
    """The time law of each stroke, its settings checked (``invert`` too: the last setting of a write)."""
    return TimeLaw(*check_settings(control_rate_hz, speed_m_s, duration_s, profile, invert), profile, max_samples)


def travel_between(lift_m, speed_m_s, profile) -> Travel:
    """The moves in the air between strokes, their settings checked."""
    if profile not in ("minimum_jerk", "constant"):
        raise WriteError(f"unknown travel_profile {profile!r}; expected minimum_jerk or constant")
    return Travel(check_number("lift_m", lift_m), check_number("travel_speed_m_s", speed_m_s), profile)


def check_outputs(resolution, gif_fps, limits: WriteLimits = DEFAULT_LIMITS) -> float:
    """The character box's pixels and the animation's frame rate, checked; the frame rate."""
    if int(check_number("resolution", resolution)) != resolution or resolution < 16:
        raise WriteError(f"resolution must be an integer >= 16, got {resolution!r}")
    check_count("resolution", int(resolution), "max_resolution", limits)
    return check_number("gif_fps", gif_fps)


def write_text(
    text: str | None = None,
    *,
    strokes: str | Path | None = None,
    image: str | Path | None = None,
    font: str | Path | None = None,
    font_index: int = 0,
    method: str = "oracle",
    checkpoint=None,
    out_dir: str | Path | None = None,
    control_rate_hz: float = 100.0,
    speed_m_s: float = 0.04,
    duration_s=None,
    profile: str = "minimum_jerk",
    lift_m: float = 0.02,
    travel_speed_m_s: float = 0.1,
    travel_profile: str = "minimum_jerk",
    resolution: int = 128,
    gif_fps: float = 20.0,
    device: str = "cpu",
    fallback: str = "oracle",
    invert="auto",
    seed: int = 0,
    formats="csv",
    export: ExportConfig | None = None,
    limits: WriteLimits = DEFAULT_LIMITS,
    waypoints: int | None = None,
) -> list[dict]:
    """Write each character of ``text`` (or the folder or SVG file ``strokes``; or the one character of
    ``text`` as ``image`` shows it; or each of ``text`` as ``font`` draws it) into its own out folder.

    One character: ``out_dir`` (default ``./<character>_write/``); several: ``out_dir/<nn>_<character>/``
    (default ``./<text>_write/``).  Every character is composed before any is written, so an error
    in any of them writes nothing.  ``formats``: the trajectory's files, as ``format=`` takes them
    (``"csv,svg,gcode,ros2,mp4"``; ``calligraphy.writing.exports``), with ``export``'s settings (None: the
    defaults).  Returns one summary per character.  Anything asked beyond ``limits``
    (calligraphy/writing/limits.py) is a WriteError naming the bound.  ``waypoints``: a stroke's waypoints for
    the methods without a run (None: ``RUNLESS_WAYPOINTS``); with ``checkpoint`` the run's, and giving it is an error.
    """
    exports = Exports.asked(formats, export)
    law = time_law(control_rate_hz, speed_m_s, duration_s, profile, invert, limits.max_samples)
    travel = travel_between(lift_m, travel_speed_m_s, travel_profile)
    gif_fps = check_outputs(resolution, gif_fps, limits)
    # every character checked before the run loads
    sources = character_sources(text, strokes, invert, image, font, font_index, limits)
    ctx, run_info = _context(method, checkpoint, device, fallback, limits, waypoints)
    paper = replace(ctx.writer, resolution=int(resolution))
    composed = [
        compose_character(src, name, method, ctx, paper, law, travel, run_info, gif_fps, seed, exports, limits)
        for src, name in sources
    ]
    targets = out_folders([name for _, name in sources], out_dir)
    results = []
    for target, (files, summary) in zip(targets, composed):
        publish(target, files)
        results.append({"out_dir": str(target), "files": [str(target / n) for n in files], **summary})
    return results


def character_sources(
    text: str | None, strokes, invert, image=None, font=None, font_index: int = 0, limits=DEFAULT_LIMITS
) -> list[tuple[object, str]]:
    """(strokes, name) of each character to write, each within ``limits``' strokes (``find_sources``)."""
    sources = find_sources(text, strokes, invert, image, font, font_index, limits)
    for source, name in sources:
        check_count(f"the strokes of {name}", len(source.types), "max_strokes", limits)
    return sources


def find_sources(text: str | None, strokes, invert, image, font, font_index: int, limits) -> list[tuple[object, str]]:
    """The user's ``strokes``; a character's ``image`` cut into the data's strokes of it; each of
    ``text``'s characters drawn in ``font`` and cut so; or each of ``text``'s characters as the data has it."""
    if strokes is not None:
        if text is not None or image is not None or font is not None:
            raise WriteError(
                "strokes= gives the character's strokes itself: give no character=, text=, image= or font= with it"
            )
        check_strokes_input(strokes, limits)
        source = _source(None, strokes, invert)
        return [(source, source.name)]
    if not isinstance(text, str) or not text.strip():
        raise WriteError(
            "give character=<one character>, text=<characters> or strokes=<folder of its stroke images, or an .svg file>"
        )
    chars = [c for c in text if not c.isspace()]
    check_count("the characters of text=", len(chars), "max_characters", limits)
    if image is not None and chars == [UNREAD]:
        if font is not None:
            raise WriteError("image= without a character reads the character from the image: give no font= with it")
        return [unknown_source(image, invert, limits)]
    if image is not None:
        if font is not None or len(chars) != 1:
            raise WriteError("image= shows one character: give it with character=<that character> (and no font=)")
        return [(image_source(image, chars[0], invert, limits), chars[0])]
    if font is not None:
        return [(font_source(font, font_index, c), c) for c in chars]
    return [(_source(c, None, invert), c) for c in chars]


def image_source(image, char: str, invert, limits: WriteLimits = DEFAULT_LIMITS) -> ImageStrokes:
    """A character's image, cut into the data's strokes of ``char``."""
    gray = read_stroke_image(image, limits)
    dark = character_ink_is_dark(gray) if invert == "auto" else not invert
    try:
        check_ink(character_ink(gray, dark), Path(image))
        return image_strokes(gray, char, dark, source=Path(image))
    except CharacterError as e:
        raise WriteError(f"image {image}: {e}") from None


def unknown_source(image, invert, limits: WriteLimits = DEFAULT_LIMITS) -> tuple[ImageStrokes, str]:
    """A character's image the user does not name: read among the data's, else split by its skeleton;
    named by the character read, or by the image's stem on the skeleton path."""
    gray = read_stroke_image(image, limits)
    dark = character_ink_is_dark(gray) if invert == "auto" else not invert
    try:
        found = unknown_strokes(gray, dark, source=Path(image))
    except CharacterError as e:
        raise WriteError(f"image {image}: {e}") from None
    name = found.strokes.char if found.path == "recognised" else Path(image).stem
    return replace(found.strokes, found=found.record()), name


def font_source(font, index: int, char: str) -> ImageStrokes:
    """``char`` drawn in the user's font, cut into the data's strokes of it."""
    try:
        glyph = render_glyph(char, font, index)
        return image_strokes(glyph, char, True, source=Path(f"{font}#{char}"))
    except (FontError, CharacterError) as e:
        raise WriteError(str(e)) from None


def out_folders(names: list[str], out_dir: str | Path | None) -> list[Path]:
    """One out folder per character: ``out_dir`` (default ``./<character>_write/``) for one,
    ``out_dir/<nn>_<character>/`` (default ``./<text>_write/``) for several; none may be a file."""
    if len(names) == 1:
        targets = [Path(out_dir) if out_dir is not None else Path(f"{names[0]}_write")]
    else:
        root = Path(out_dir) if out_dir is not None else Path(f"{''.join(names)}_write")
        targets = [root / f"{i + 1:02d}_{name}" for i, name in enumerate(names)]
    for target in targets:
        if target.exists() and not target.is_dir():
            raise WriteError(f"out: {target} exists and is not a folder")
    return targets


def write_character(character: str | None = None, **kwargs) -> dict:
    """Write one character (from the data, or ``strokes=<folder>`` or ``<file>.svg``); see ``write_text`` for the settings."""
    if character is not None and (not isinstance(character, str) or len(character) != 1):
        raise WriteError(f"character must be one character, got {character!r} (several: text=...)")
    (result,) = write_text(character, **kwargs)
    return result
