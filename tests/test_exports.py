"""write.py format=csv,svg,gcode,ros2,mp4: each export read back and checked against what the robot wrote.

One character (永 by its oracle waypoints, through write.py as a user types it) is written in every
format once; each test reads one file back with a reader of its own (the project's SVG reader and an
OpenCV rasterisation, a G-code parser, yaml.safe_load against the ROS 2 message's definition, imageio's
ffmpeg reader) and compares it with the written image, the writer's brush path or joints.csv.
"""

import csv
import json
import math
import runpy
import sys
import xml.etree.ElementTree as ET
from dataclasses import replace
from pathlib import Path

import cv2
import imageio.v3 as iio
import numpy as np
import pytest
import torch
import yaml
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf
from PIL import Image

from calligraphy.config.export import FORMAT_NAMES, ExportConfig, GcodeExport, Mp4Export, Ros2Export
from calligraphy.writing.animation import HOLD_S, writing_frames
from calligraphy.writing.character import svg_strokes
from calligraphy.writing.exports.formats import FORMATS, Exports, export_files
from calligraphy.writing.exports.gcode import writing_gcode
from calligraphy.writing.exports.ros2 import ARG_MAX_BYTES, joint_trajectory_message
from calligraphy.writing.exports.source import ExportSource
from calligraphy.writing.exports.video import mp4_frames
from calligraphy.writing.from_config import export_settings
from calligraphy.writing.stroke import write_stroke
from calligraphy.writing.svg import rasterise_path, read_svg
from envs import RobotWriter, WriterConfig
from envs.path import dense_path
from envs.trajectory import TimeLaw, Travel, character_trajectory

ROOT = Path(__file__).resolve().parents[1]
RES = 128  # the character box's pixels for the IoU checks (write.py's default resolution)
SIDE_MM, PRESS_MM = 60.0, 20.0  # the default board: a 0.06 m writing area, 0.02 m press at z = 1
SVG_NS = "{http://www.w3.org/2000/svg}"
OUTLINE_IOU = (
    0.95  # the traced outline against the written image at 128 px (measured 0.982 for 永; its strokes >= 0.964)
)
CENTRE_IOU = 0.65  # a constant-width line against a brush stroke that swells and tapers (measured 0.749)
# the G-code's writing moves against the writer's brush path: every move ends on it (measured 0.8 um: the
# file's 1 um), and the path keeps near the moves, whose 100 Hz chords cut its sharpest corner (measured 0.08 mm)
ON_PATH_MM, NEAR_PATH_MM = 0.005, 0.1
TIME_TOL = 1e-3  # the G-code's writing time at its feeds against the time law's, relative (measured < 1e-4)


@pytest.fixture(scope="module")
def out(tmp_path_factory):
    """永 written by write.py in every format, as a user types it."""
    folder = tmp_path_factory.mktemp("exports") / "yong"
    argv = [str(ROOT / "write.py"), "character=永", "method=oracle", f"out={folder}", "format=csv,svg,gcode,ros2,mp4"]
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(sys, "argv", argv)
        runpy.run_path(str(ROOT / "write.py"), run_name="__main__")
    return folder


@pytest.fixture(scope="module")
def record(out):
    return json.loads((out / "waypoints.json").read_text())


def stroke_waypoints(record) -> np.ndarray:
    """(K, N, 3) the waypoints the writer wrote, from waypoints.json."""
    return np.array([[w["normalized"] for w in s["waypoints"]] for s in record["strokes"]])


def written_strokes(record) -> np.ndarray:
    """(K, RES, RES) bool: what the simulated robot writes for waypoints.json's waypoints."""
    wps = torch.from_numpy(stroke_waypoints(record)).float()
    k, n = wps.shape[:2]
    image = (
        RobotWriter(WriterConfig(n_waypoints=n, resolution=RES), seed=0)
        .write(wps.reshape(k, 3 * n), torch.Generator())
        .image
    )
    return image[:, 0].numpy() >= 0.5


def iou(a: np.ndarray, b: np.ndarray) -> float:
    return float((a & b).sum() / (a | b).sum())


def test_every_format_is_written_and_listed(out, record):
    assert tuple(FORMATS) == FORMAT_NAMES  # the names write.py checks are the formats written
    files = {"waypoints.json", "preview.png", "writing.gif"} | {f.file for f in FORMATS.values()}
    assert {p.name for p in out.iterdir()} == files
    assert set(record["exports"]) == {f.file for f in FORMATS.values()} and record["trajectory"]["file"] == "joints.csv"


def test_the_export_yaml_is_the_dataclass_defaults():
    """conf/export/default.yaml documents every value; it must be the code's defaults, not drift from them."""
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        cfg = compose("write")
    assert OmegaConf.to_object(cfg.export) == OmegaConf.to_object(OmegaConf.structured(ExportConfig()))
    assert cfg.format == "csv"  # the default writes joints.csv, as before the exports


# ---- SVG ------------------------------------------------------------------------------------------
def test_svg_outlines_read_back_as_the_written_strokes(out, record):
    paths = read_svg(out / "strokes.svg")  # the project's reader: the outline layer (the centre lines are fill="none")
    written = written_strokes(record)
    masks = np.stack([rasterise_path(p, RES) > 0 for p in paths])
    assert len(paths) == len(written)
    assert iou(masks.any(0), written.any(0)) > OUTLINE_IOU
    assert min(iou(m, w) for m, w in zip(masks, written)) > OUTLINE_IOU - 0.03
    # write.py strokes=strokes.svg reads it as the character it is: its strokes' order and types
    again = svg_strokes(out / "strokes.svg")
    assert again.types == [s["type"]["letter"] for s in record["strokes"]]


def centre_lines(svg_file: Path) -> list[tuple[np.ndarray, float, tuple[float, float]]]:
    """The centre-line layer's paths: (points in mm, stroke-width in mm, data-width-mm's range)."""
    root = ET.parse(svg_file).getroot()
    assert (root.get("width"), root.get("height"), root.get("viewBox")) == ("60mm", "60mm", "0 0 60 60")
    layer = next(g for g in root.iter(f"{SVG_NS}g") if g.get("id") == "centre-line")
    assert layer.get("fill") == "none"
    lines = []
    for p in layer.iter(f"{SVG_NS}path"):
        words = p.get("d").replace(",", " ").split()
        assert words[0] == "M" and set(words[3::3]) == {"L"}  # M x,y L x,y L ...: a polyline
        pts = np.array([[float(words[i]), float(words[i + 1])] for i in range(1, len(words), 3)])
        lo, hi = (float(v) for v in p.get("data-width-mm").split())
        lines.append((pts, float(p.get("stroke-width")), (lo, hi)))
    return lines


def test_svg_centre_lines_at_their_width_cover_the_written_strokes(out, record):
    lines = centre_lines(out / "strokes.svg")
    written = written_strokes(record)
    px = RES / SIDE_MM
    drawn = []
    for pts, width, (lo, hi) in lines:
        assert lo <= width <= hi and hi > lo  # the mean of a brush that swells and tapers
        canvas = np.zeros((RES, RES), np.uint8)
        cv2.polylines(canvas, [np.round(pts * px - 0.5).astype(np.int32)], False, 1, max(1, round(width * px)))
        drawn.append(canvas > 0)
    assert len(drawn) == len(written)
    assert iou(np.any(drawn, 0), written.any(0)) > CENTRE_IOU


# ---- G-code ---------------------------------------------------------------------------------------
def gcode_strokes(text: str) -> tuple[list[np.ndarray], list[np.ndarray], set[float]]:
    """Parse G-code into each stroke's writing moves: (per stroke (n, 3) points from the plunge on,
    per stroke (n - 1,) feeds of the moves between them, the Z of every G0 move)."""
    pos = {"X": math.nan, "Y": math.nan, "Z": math.nan}
    strokes, feeds, g0_z = [], [], set()
    for line in text.splitlines():
        words = line.partition(";")[0].split()
        if not words:
            continue
        code, args = words[0], {w[0]: float(w[1:]) for w in words[1:]}
        assert code in ("G0", "G1", "G20", "G21", "G90"), line
        pos.update({k: v for k, v in args.items() if k in pos})
        if code == "G0":
            g0_z.add(pos["Z"])
            writing = False
        elif code == "G1":
            if not writing:  # the plunge: a stroke starts where it ends
                strokes.append([[pos["X"], pos["Y"], pos["Z"]]])
                feeds.append([])
                writing = True
                continue
            strokes[-1].append([pos["X"], pos["Y"], pos["Z"]])
            feeds[-1].append(args["F"])
    return [np.array(s) for s in strokes], [np.array(f) for f in feeds], g0_z


def brush_paths(record) -> list[np.ndarray]:
    """Per stroke the brush path the writer follows, in the default machine frame (mm: X right, Y up from
    the bottom-left corner, Z down by the press): pressed in at the first waypoint, the spline, lifted out."""
    wps = torch.from_numpy(stroke_waypoints(record))
    fine = dense_path(wps, 64, "catmull_rom").numpy()  # the writer's spline (envs.trajectory samples it so)
    paths = []
    for f in fine:
        xyz = np.stack([f[:, 0] * SIDE_MM, SIDE_MM - f[:, 1] * SIDE_MM, -f[:, 2] * PRESS_MM], axis=1)
        paths.append(np.concatenate([xyz[:1] * [1, 1, 0], xyz, xyz[-1:] * [1, 1, 0]]))
    return paths


def distances(points: np.ndarray, line: np.ndarray) -> np.ndarray:
    """Each point's distance to the polyline ``line``."""
    a, b = line[:-1], line[1:]
    ab = b - a
    t = np.clip(((points[:, None] - a) * ab).sum(-1) / np.maximum((ab * ab).sum(-1), 1e-12), 0, 1)
    return np.linalg.norm(points[:, None] - (a + t[..., None] * ab), axis=-1).min(1)


def test_gcode_follows_the_brush_path_at_the_time_laws_feeds(out, record):
    text = (out / "writing.gcode").read_text()
    strokes, feeds, g0_z = gcode_strokes(text)
    paths = brush_paths(record)
    assert len(strokes) == len(paths) and g0_z == {20.0}  # every travel at the safe height
    pen_down = pen_down_seconds(record)
    for moves, feed, path, seconds in zip(strokes, feeds, paths, pen_down):
        assert distances(moves, path).max() < ON_PATH_MM and distances(path, moves).max() < NEAR_PATH_MM
        at_feeds = (np.linalg.norm(np.diff(moves, axis=0), axis=1) / feed * 60).sum()
        assert at_feeds == pytest.approx(seconds, rel=TIME_TOL)
    assert "0 moves slowed" in text  # the default feed limit is above the time law's peak


def pen_down_seconds(record) -> list[float]:
    """Per stroke, the time the brush is on the paper (press, stroke, rise) by the trajectory's segments."""
    spans = {}
    for seg in record["trajectory"]["segments"]:
        if seg["pen"] == 1:
            lo, hi = spans.get(seg["stroke"], (math.inf, -math.inf))
            spans[seg["stroke"]] = (min(lo, seg["start_s"]), max(hi, seg["end_s"]))
    return [hi - lo for lo, hi in (spans[k] for k in sorted(spans))]


def trajectory_of(record, law: TimeLaw | None = None) -> ExportSource:
    """The write's trajectory made again from waypoints.json's waypoints (6 decimals) and the writer's defaults,
    for other settings."""
    law = law or TimeLaw()
    traj = character_trajectory(list(stroke_waypoints(record)), WriterConfig(resolution=RES), law, Travel())
    types = tuple(s["type"]["letter"] for s in record["strokes"])
    return ExportSource(traj, WriterConfig(resolution=RES), types, record["character"], law)


def test_gcode_settings_place_the_character_on_the_machine(out, record):
    """Inches, an origin, +Y down and a pen (press_scale 0): the same moves, in that frame."""
    written = trajectory_of(record)
    cfg = GcodeExport(units="inch", origin_mm=(100.0, 50.0), y_up=False, z_paper_mm=-3.0, press_scale=0.0)
    text = writing_gcode(written, cfg).decode()
    assert "G20" in text and "G21" not in text
    strokes, _, g0_z = gcode_strokes(text)
    assert len(g0_z) == 1 and g0_z.pop() == pytest.approx((-3.0 + 20.0) / 25.4, abs=1e-4)
    for moves, path in zip(strokes, brush_paths(record)):
        assert np.allclose(moves[:, 2], -3.0 / 25.4, atol=1e-4)  # a pen stays at the paper
        machine = np.stack([100.0 + path[:, 0], 50.0 + SIDE_MM - path[:, 1]], axis=1) / 25.4
        assert distances(moves[:, :2], machine).max() < ON_PATH_MM / 25.4 + 1e-4  # the file's 0.1 mil
    slow = writing_gcode(written, replace(cfg, units="mm", feed_max_mm_min=1000.0)).decode()
    feeds = np.concatenate(gcode_strokes(slow)[1])
    assert feeds.max() == 1000.0 and "0 moves slowed" not in slow


# ---- ROS 2 ----------------------------------------------------------------------------------------
# trajectory_msgs/msg/JointTrajectory and the messages in it, as their .msg files define them: what
# rosidl_runtime_py.set_message_fields (ros2 topic pub) accepts for each field
FLOAT64_SEQ, STRING_SEQ = "float64[]", "string[]"
TIME = {"sec": "int32", "nanosec": "uint32"}  # builtin_interfaces/Time and Duration
MESSAGE = {
    "header": {"stamp": TIME, "frame_id": "string"},  # std_msgs/Header
    "joint_names": STRING_SEQ,
    "points": [  # JointTrajectoryPoint[]
        {
            "positions": FLOAT64_SEQ,
            "velocities": FLOAT64_SEQ,
            "accelerations": FLOAT64_SEQ,
            "effort": FLOAT64_SEQ,
            "time_from_start": TIME,
        }
    ],
}


def check_fields(value, spec, where="msg"):
    """``value`` as set_message_fields would set it on a message of ``spec``: known fields, right types."""
    if isinstance(spec, dict):
        assert isinstance(value, dict) and set(value) <= set(spec), f"{where}: {sorted(set(value) - set(spec))}"
        for k, v in value.items():
            check_fields(v, spec[k], f"{where}.{k}")
    elif isinstance(spec, list):
        assert isinstance(value, list), where
        for i, v in enumerate(value):
            check_fields(v, spec[0], f"{where}[{i}]")
    elif spec == FLOAT64_SEQ:
        assert isinstance(value, list) and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
    elif spec == STRING_SEQ:
        assert isinstance(value, list) and all(isinstance(v, str) for v in value), where
    elif spec == "string":
        assert isinstance(value, str), where
    else:
        assert type(value) is int and (0 <= value < 2**32 if spec == "uint32" else -(2**31) <= value < 2**31), where


def joints_csv(out: Path) -> tuple[np.ndarray, np.ndarray]:
    with open(out / "joints.csv") as f:
        rows = list(csv.DictReader(f))
    t = np.array([float(r["t_s"]) for r in rows])
    return t, np.array([[float(r[f"j{j}_rad"]) for j in range(1, 5)] for r in rows])


def test_ros2_yaml_is_a_joint_trajectory_of_joints_csv(out):
    raw = (out / "joint_trajectory.yaml").read_bytes()
    assert len(raw) < ARG_MAX_BYTES  # ros2 topic pub "$(cat ...)": one argument of a Linux command line
    msg = yaml.safe_load(raw)
    check_fields(msg, MESSAGE)
    assert msg["joint_names"] == ["j1", "j2", "j3", "j4"] and msg["header"]["stamp"] == {"sec": 0, "nanosec": 0}
    t, q = joints_csv(out)
    points = msg["points"]
    times = np.array([p["time_from_start"]["sec"] + p["time_from_start"]["nanosec"] * 1e-9 for p in points])
    pos = np.array([p["positions"] for p in points])
    vel = np.array([p["velocities"] for p in points])
    assert len(points) == len(t) and np.abs(pos - q).max() <= 1e-9
    assert np.all(np.diff(times) > 0) and np.allclose(times, t + Ros2Export().lead_in_s, atol=1e-9)
    assert np.all(vel[0] == 0) and np.all(vel[-1] == 0)  # starts and ends at rest
    # velocities are the positions' rate: the central difference, and integrated they give the positions back
    assert np.allclose(vel[1:-1], (q[2:] - q[:-2]) / (t[2:] - t[:-2])[:, None], atol=1e-5)
    integrated = q[0] + np.concatenate([np.zeros((1, 4)), np.cumsum((vel[1:] + vel[:-1]) / 2 * np.diff(t)[:, None], 0)])
    assert np.abs(integrated - q).max() < 2e-3  # radians, over the whole 7 s character


def test_ros2_every_keeps_every_nth_row_and_the_last(record):
    written = trajectory_of(record)
    t, q = written.traj.t, written.traj.joints
    msg = joint_trajectory_message(written, Ros2Export(every=7, lead_in_s=0.0, joint_names=tuple("abcd")))
    rows = list(range(0, len(t), 7)) + ([len(t) - 1] if (len(t) - 1) % 7 else [])
    assert msg["joint_names"] == list("abcd") and len(msg["points"]) == len(rows)
    assert np.allclose([p["positions"] for p in msg["points"]], q[rows], atol=1e-9)
    assert msg["points"][0]["time_from_start"] == {"sec": 0, "nanosec": 0}


def test_a_ros2_file_too_long_for_one_argument_warns(record):
    """At 200 Hz 永 is about 1,380 points, over the 128 KiB ros2 topic pub's one argument takes: a warning
    names the setting that shortens it, and every=2 brings it under."""
    written = trajectory_of(record, TimeLaw(control_rate_hz=200.0))
    files, warnings = export_files(Exports.asked("ros2"), written)
    assert len(files["joint_trajectory.yaml"]) > ARG_MAX_BYTES
    assert len(warnings) == 1 and "raise export.ros2.every (now 1)" in warnings[0]
    settings = ExportConfig(ros2=Ros2Export(every=2))
    files, warnings = export_files(Exports.asked("ros2", settings), written)
    assert len(files["joint_trajectory.yaml"]) < ARG_MAX_BYTES and warnings == []


# ---- MP4 ------------------------------------------------------------------------------------------
def test_mp4_is_the_gifs_frames_with_the_hold(out):
    video = iio.imread(out / "writing.mp4", index=None)  # imageio's ffmpeg reader
    samples = len(joints_csv(out)[0])
    # a frame every 1 / gif_fps s of the 100 Hz trajectory (every 5th sample) and its end, then the 1 s hold
    assert video.shape[0] == (samples - 1) // 5 + 1 + round(HOLD_S * 20) and video.shape[1:] == (192, 192, 3)
    gif = Image.open(out / "writing.gif")
    gif.seek(gif.n_frames - 1)
    last = np.asarray(gif.convert("RGB")).astype(float)
    assert np.abs(video[-1].astype(float) - last).mean() < 4  # the finished character, as H.264 keeps it


def test_mp4_size_px_draws_its_own_frames(record):
    """size_px draws the animation again at that size: at the GIF's size, the GIF's frames and the hold."""
    base = trajectory_of(record)
    frames = writing_frames(base.traj, base.writer, 192, 20.0)
    own = mp4_frames(replace(base, frames=None), Mp4Export(size_px=192))
    assert len(own) == len(frames) + round(HOLD_S * 20) and all(np.array_equal(a, b) for a, b in zip(own, frames))
    assert all(np.array_equal(f, frames[-1]) for f in own[len(frames) :])


# ---- refusals -------------------------------------------------------------------------------------
def run_write_py(argv: list[str], monkeypatch, capsys) -> tuple[int, str]:
    monkeypatch.setattr(sys, "argv", [str(ROOT / "write.py"), *argv])
    with pytest.raises(SystemExit) as e:
        runpy.run_path(str(ROOT / "write.py"), run_name="__main__")
    return e.value.code, capsys.readouterr().err


@pytest.mark.parametrize(
    "arg, message",
    [
        ("format=csv,pdf", "error: unknown format 'pdf'; known: csv, svg, gcode, ros2, mp4\n"),
        ("format=", "error: format needs one or more of csv, svg, gcode, ros2, mp4"),
        ("export.ros2.every=0", "error: export.ros2.every must be an integer >= 1, got 0\n"),
        ("export.gcode.units=cm", "error: export.gcode.units must be one of mm, inch, got 'cm'\n"),
        ("export.mp4.size_px=100", "error: export.mp4.size_px must be null or a multiple of 16 in [64, 2048], got 100"),
    ],
)
def test_bad_formats_and_settings_are_one_error_line(arg, message, tmp_path, monkeypatch, capsys):
    code, err = run_write_py(["character=永", "method=oracle", f"out={tmp_path / 'x'}", arg], monkeypatch, capsys)
    assert code == 1 and err.startswith(message) and err.count("\n") == 1 and not (tmp_path / "x").exists()


def test_formats_parse_as_typed(tmp_path):
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        cfg = compose("write", overrides=["format=[ros2, SVG]", "export.gcode.units=inch"])
    assert export_settings(cfg).gcode.units == "inch"
    assert Exports.asked(cfg.format).formats == ("ros2", "svg") and Exports.asked("csv, gcode,csv").formats == (
        "csv",
        "gcode",
    )


# ---- a single stroke ------------------------------------------------------------------------------
def test_a_stroke_is_exported_from_its_own_trajectory(tiny_run, tmp_path):
    """write_stroke's trajectory starts pressed at its first waypoint: the G-code plunges straight to that
    depth, the SVG holds the one stroke typed, the ROS 2 points are joints.csv's rows."""
    image = tmp_path / "stroke.png"
    canvas = np.full((200, 200), 255, np.uint8)
    cv2.line(canvas, (40, 110), (165, 92), 0, 16)
    cv2.imwrite(str(image), canvas)
    result = write_stroke(tiny_run, image, stroke="横", out_dir=tmp_path / "o", formats="svg,gcode,ros2,mp4")
    out = tmp_path / "o"
    assert {p.name for p in out.iterdir()} == {
        "waypoints.json",
        "preview.png",
        "writing.gif",
        *(FORMATS[f].file for f in ("svg", "gcode", "ros2", "mp4")),
    }
    video = iio.imread(out / "writing.mp4", index=None)  # a stroke's animation too: writing.gif's frames
    assert len(video) >= Image.open(out / "writing.gif").n_frames
    assert sorted(result["files"]) == sorted(str(p) for p in out.iterdir())
    record = json.loads((out / "waypoints.json").read_text())
    assert record["trajectory"]["file"] is None  # format= left joints.csv out
    assert svg_strokes(out / "strokes.svg").types == ["j"]
    (moves,), _, _ = gcode_strokes((out / "writing.gcode").read_text())
    first = np.array(record["waypoints"][0]["normalized"])
    assert moves[0] == pytest.approx([first[0] * SIDE_MM, SIDE_MM - first[1] * SIDE_MM, -first[2] * PRESS_MM], abs=2e-3)
    points = yaml.safe_load((out / "joint_trajectory.yaml").read_text())["points"]
    assert len(points) == record["trajectory"]["samples"]
