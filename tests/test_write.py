"""write.py / calligraphy.writing.stroke: a stroke PNG drawn here -> waypoints.json, joints.csv, preview.png,
and a clear error with nothing written for every input it cannot use."""

import csv
import json
import math
import shutil
import struct
import subprocess
import sys
import zlib
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch
from PIL import Image

from calligraphy.config.schema import CROP_MARGIN
from calligraphy.core.checkpoint import CHECKPOINT
from calligraphy.nets.writers import DEFAULT_WRITER
from calligraphy.writing.errors import WriteError
from calligraphy.writing.image_input import preprocess_stroke, read_stroke_image
from calligraphy.writing.outputs import (
    ANIMATION,
    JOINTS,
    OUTPUTS,
    PREVIEW,
    WAYPOINTS,
    joint_trajectory,
    preview_size,
    stage_and_publish,
)
from calligraphy.writing.stroke import write_stroke
from envs import BoardFrame, WriterConfig

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def run(tiny_run):
    return tiny_run


def draw_stroke(path: Path, dark_ink: bool = True) -> Path:
    """A thick slanted 横 on paper, 200x200 (not from the data set)."""
    paper, ink = (255, 0) if dark_ink else (0, 255)
    img = np.full((200, 200), paper, np.uint8)
    cv2.line(img, (40, 110), (165, 92), ink, 16)
    assert cv2.imwrite(str(path), img)
    return path


@pytest.fixture
def stroke_png(tmp_path):
    return draw_stroke(tmp_path / "stroke.png")


def fk(joints: np.ndarray, geo) -> np.ndarray:
    """Forward kinematics in numpy (envs/kernels/fk.py's geometry), independent of the Warp kernel."""
    q1, q2, q3 = joints[:, 0], joints[:, 1], joints[:, 2]
    reach = geo.upper_arm * np.cos(q2) + geo.forearm * np.cos(q2 + q3) + geo.tool_offset
    height = geo.shoulder_height + geo.upper_arm * np.sin(q2) + geo.forearm * np.sin(q2 + q3) - geo.brush_length
    return np.stack([reach * np.cos(q1), reach * np.sin(q1), height], axis=1)


def nothing_written(out: Path) -> bool:
    leftovers = list(out.parent.glob(f".{out.name}.*"))  # the staging folder
    return (not out.exists() or not any(out.iterdir())) and not leftovers


# ---- the outputs -------------------------------------------------------------------------------
def test_write_stroke_writes_waypoints_joints_and_preview(run, stroke_png, tmp_path):
    out = tmp_path / "out"
    rate, duration = 50, 1.2
    result = write_stroke(run, stroke_png, stroke="横", out_dir=out, control_rate_hz=rate, duration_s=duration)
    assert sorted(p.name for p in out.iterdir()) == sorted(OUTPUTS)
    assert result["class"] == "j" and result["files"] == [str(out / n) for n in OUTPUTS]
    geo = WriterConfig().geometry  # the tiny run uses the default robot

    record = json.loads((out / WAYPOINTS).read_text())
    assert record["class"]["letter"] == "j" and record["class"]["name"] == "横"
    wps = np.array([w["normalized"] for w in record["waypoints"]])
    assert wps.shape == (6, 3) and (wps >= 0).all() and (wps <= 1).all()
    base = np.array([w["base_m"] for w in record["waypoints"]])
    assert np.allclose(base, BoardFrame().to_base(torch.tensor(wps)).numpy(), atol=1e-6)
    wp_joints = np.array([w["joints_rad"] for w in record["waypoints"]])
    assert np.allclose(fk(wp_joints, geo), base, atol=1e-5)
    state = torch.load(run / CHECKPOINT, weights_only=False)
    assert record["run"]["fingerprint"] == state["fingerprint"] and record["run"]["experiment"] == "smoke"
    assert record["run"]["run_dir"] == str(run.resolve())
    assert 0 <= record["written"]["iou"] <= 1

    with open(out / JOINTS) as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0]) == ["t_s", "j1_rad", "j2_rad", "j3_rad", "j4_rad", "tip_x_m", "tip_y_m", "tip_z_m", "pen"]
    table = np.array([[float(v) for v in r.values()] for r in rows])
    assert (table[:, 8] == 1).all()  # one stroke: the brush is on the paper throughout
    assert len(table) == round(duration * rate) + 1 == record["trajectory"]["samples"]
    assert np.allclose(np.diff(table[:, 0]), 1 / rate)
    joints, tips = table[:, 1:5], table[:, 5:8]
    lim = np.radians([geo.j1_limits, geo.j2_limits, geo.j3_limits])
    assert ((joints[:, :3] >= lim[:, 0]) & (joints[:, :3] <= lim[:, 1])).all()
    assert np.allclose(joints[:, 3], math.radians(geo.j4))
    assert np.abs(fk(joints, geo) - tips).max() < 1e-5  # metres: the tip columns are where the joints put it
    # the brush starts on the first waypoint and ends on the last
    assert np.abs(tips[0] - base[0]).max() < 1e-5 and np.abs(tips[-1] - base[-1]).max() < 1e-5

    preview = cv2.imread(str(out / PREVIEW), cv2.IMREAD_GRAYSCALE)
    assert preview is not None and preview.shape == preview_size(32)
    assert (preview < 128).any() and (preview > 200).any()  # ink on paper

    gif = Image.open(out / ANIMATION)  # the brush along the trajectory (Pillow merges frames that do not change)
    assert gif.n_frames > 10 and gif.size == (192, 192)
    gif.seek(0)
    first = np.asarray(gif.convert("L"))
    gif.seek(gif.n_frames - 1)
    last = np.asarray(gif.convert("L"))
    assert (last < 128).sum() > (first < 128).sum()  # the ink grows as the brush moves


def test_time_law_speed_and_profiles():
    cfg = WriterConfig(interpolation="linear")
    line = np.array([[0.2, 0.5, 0.3], [0.8, 0.5, 0.3]] + [[0.8, 0.5, 0.3]] * 4)  # 0.6 x 6 cm = 36 mm
    traj = joint_trajectory(line, cfg, control_rate_hz=100, speed_m_s=0.04, profile="constant")
    assert traj.path_length_m == pytest.approx(0.036, rel=1e-6)
    assert traj.duration_s == pytest.approx(0.9, rel=1e-6) and len(traj.t) == 91
    steps = np.linalg.norm(np.diff(traj.tip, axis=0), axis=1)
    assert np.allclose(steps, 0.04 / 100, atol=2e-6)  # constant: 0.4 mm per control period
    smooth = joint_trajectory(line, cfg, control_rate_hz=100, speed_m_s=0.04)  # minimum jerk
    steps = np.linalg.norm(np.diff(smooth.tip, axis=0), axis=1)
    assert steps[0] < 2e-5 and steps[-1] < 2e-5 and steps.max() == pytest.approx(1.875 * 0.0004, rel=0.02)
    still = joint_trajectory(np.full((6, 3), 0.5), cfg, control_rate_hz=100)
    assert len(still.t) == 2 and still.path_length_m == 0  # a brush that does not move: one period


def test_unreachable_stroke_errors_or_clamps_as_the_robot_config_says():
    far = {"board": {"centre": (0.36, 0.0)}}  # the far edge of the writing area leaves the arm's reach
    line = np.array([[0.5, 0.9, 0.2], [0.5, 0.0, 0.2]] + [[0.5, 0.0, 0.2]] * 4)
    with pytest.raises(WriteError, match="leaves the arm's reach or joint limits at t = .* on_unreachable=error"):
        joint_trajectory(line, WriterConfig.from_dict(far))
    cfg = WriterConfig.from_dict({**far, "on_unreachable": "clamp"})
    traj = joint_trajectory(line, cfg)
    lim = cfg.geometry.limits().double().numpy()
    assert traj.clamped_samples > 0
    assert ((traj.joints[:, :3] >= lim[:, 0] - 1e-9) & (traj.joints[:, :3] <= lim[:, 1] + 1e-9)).all()


def test_light_ink_on_dark_and_transparent_backgrounds_read_like_dark_ink(tmp_path):
    data = ("crop", CROP_MARGIN)
    dark, dark_ink = preprocess_stroke(read_stroke_image(draw_stroke(tmp_path / "a.png")), *data, 32)
    light, light_ink = preprocess_stroke(read_stroke_image(draw_stroke(tmp_path / "b.png", dark_ink=False)), *data, 32)
    assert dark_ink and not light_ink and np.array_equal(dark, light)
    rgba = np.zeros((200, 200, 4), np.uint8)  # a drawing tool's export: black ink, transparent black paper
    cv2.line(rgba, (40, 110), (165, 92), (0, 0, 0, 255), 16)
    cv2.imwrite(str(tmp_path / "c.png"), rgba)
    clear, _ = preprocess_stroke(read_stroke_image(tmp_path / "c.png"), *data, 32)
    assert np.array_equal(dark, clear)
    forced, _ = preprocess_stroke(read_stroke_image(tmp_path / "a.png"), *data, 32, invert=False)
    assert np.array_equal(forced, dark)


def test_publish_is_all_or_nothing(tmp_path):
    out = tmp_path / "out"
    with pytest.raises(TypeError):
        stage_and_publish(out, {"a.txt": b"1", "b.txt": None})  # fails on the second file
    assert nothing_written(out)
    out.mkdir()
    (out / "mine.txt").write_text("kept")
    (out / "a.txt").write_text("old")
    stage_and_publish(out, {"a.txt": b"new", "b.txt": b"2"})
    assert (out / "a.txt").read_text() == "new" and (out / "mine.txt").read_text() == "kept"
    assert not list(tmp_path.glob(".out.*"))


# ---- clear errors, nothing written -----------------------------------------------------------------
def _bad_image(tmp_path, kind):
    p = tmp_path / "in" / f"{kind}.png"
    p.parent.mkdir(exist_ok=True)
    if kind == "text":
        p.write_text("this is not a PNG")
    elif kind == "white":
        cv2.imwrite(str(p), np.full((200, 200), 255, np.uint8))
    elif kind == "black":
        cv2.imwrite(str(p), np.zeros((200, 200), np.uint8))
    elif kind == "suffix":
        p = p.with_suffix(".txt")
        p.write_text("hello")
    return p  # "missing": never created


@pytest.mark.parametrize(
    "kind, message",
    [
        ("missing", "image not found"),
        ("text", "not a readable image"),
        ("suffix", "not an image file"),
        ("white", "empty image"),
        ("black", "empty image"),
    ],
)
def test_bad_image_is_a_clear_error(run, tmp_path, kind, message):
    image, out = _bad_image(tmp_path, kind), tmp_path / "out"
    with pytest.raises(WriteError, match=message) as err:
        write_stroke(run, image, stroke="j", out_dir=out)
    assert str(image) in str(err.value)
    assert nothing_written(out)


def _bad_run(run, tmp_path, kind):
    folder = tmp_path / kind
    if kind == "missing":
        return folder
    folder.mkdir()
    if kind == "not_a_run":
        (folder / "notes.txt").write_text("hello")
        return folder
    shutil.copy(run / "config.yaml", folder / "config.yaml")
    shutil.copy(run / CHECKPOINT, folder / CHECKPOINT)
    if kind == "corrupt":
        (folder / CHECKPOINT).write_bytes(b"not a checkpoint" * 10)
    elif kind == "other_model":  # the config now describes a wider actor than the checkpoint holds
        text = (folder / "config.yaml").read_text()
        assert "actor_hidden: 32" in text
        (folder / "config.yaml").write_text(text.replace("actor_hidden: 32", "actor_hidden: 64"))
    return folder


@pytest.mark.parametrize(
    "kind, message",
    [
        ("missing", "does not exist"),
        ("not_a_run", "holds no config.yaml: is it a run folder"),
        ("corrupt", "corrupt or unreadable"),
        ("other_model", "belongs to another model"),
    ],
)
def test_bad_run_folder_is_a_clear_error(run, stroke_png, tmp_path, kind, message):
    folder, out = _bad_run(run, tmp_path, kind), tmp_path / "out"
    with pytest.raises(WriteError, match=message) as err:
        write_stroke(folder, stroke_png, stroke="j", out_dir=out)
    assert str(folder) in str(err.value)
    assert nothing_written(out)


@pytest.mark.parametrize(
    "stroke, message",
    [
        ("zz", r"unknown stroke class 'zz'; this model writes j \(横\), l"),
        (None, "writes 6 stroke classes: say which with stroke=<class>"),
        ("t", r"not one this model was trained on; it writes j \(横\)"),
    ],
)
def test_bad_stroke_class_is_a_clear_error(run, stroke_png, tmp_path, stroke, message):
    out = tmp_path / "out"
    with pytest.raises(WriteError, match=message):
        write_stroke(run, stroke_png, stroke=stroke, out_dir=out)
    assert nothing_written(out)


# ---- the command line ------------------------------------------------------------------------------
def test_cli_writes_the_outputs_and_reports_errors(run, stroke_png, tmp_path, script):
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    args = (f"checkpoint={run / CHECKPOINT}", f"image={stroke_png}", "stroke=j", "device=cpu")
    res = script("write.py", *args, cwd=cwd)
    assert res.returncode == 0, res.stderr[-2000:]
    out = stroke_png.parent / "stroke_write"  # the default: next to the image
    assert json.loads(res.stdout)["out_dir"] == str(out)
    assert sorted(p.name for p in out.iterdir()) == sorted(OUTPUTS)
    assert not list(cwd.iterdir())  # no Hydra output folder or log file
    res = script("write.py", f"checkpoint={run}", f"image={tmp_path / 'nope.png'}", f"out={tmp_path / 'bad'}", cwd=cwd)
    assert res.returncode == 1 and "error: image not found" in res.stderr
    assert nothing_written(tmp_path / "bad")
    res = script("write.py", "stroke=j", cwd=cwd)
    assert res.returncode == 1 and "error: give image=<png>" in res.stderr
    res = script("write.py", f"image={stroke_png}", "stroke=j", "device=cpu", f"out={tmp_path / 'shipped'}", cwd=cwd)
    assert res.returncode == 0, res.stderr[-2000:]  # no checkpoint=: the shipped writer
    source = json.loads((tmp_path / "shipped" / "waypoints.json").read_text())["run"]
    assert source["writer"] == DEFAULT_WRITER and source["card"]["commit"]


def png_header_only(width: int, height: int) -> bytes:
    """A PNG whose header promises width x height grey pixels, with a body of a few hundred bytes: a
    decompression bomb's shape (a real one decodes to width * height bytes)."""

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    return (
        b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"\0" * 4096)) + chunk(b"IEND", b"")
    )


@pytest.mark.parametrize("width, height", [(30_000, 30_000), (20_000, 16), (8_000, 7_000)])
def test_an_image_too_large_is_refused_from_its_header(tmp_path, width, height):
    """Refused before decoding: the process's peak memory stays a refusal's (30,000 x 30,000 grey pixels
    would decode to 900 MB)."""
    bomb = tmp_path / "bomb.png"
    bomb.write_bytes(png_header_only(width, height))
    script = (
        "import re, runpy, sys\nsys.argv = ['write.py', f'image={sys.argv[1]}', 'method=fit']\n"
        "try:\n    runpy.run_path('write.py', run_name='__main__')\nexcept SystemExit as e:\n    code = e.code\n"
        # VmHWM: this process's peak resident memory (ru_maxrss would count the parent's before exec)
        "print(code, re.search(r'VmHWM:\\s+(\\d+)', open('/proc/self/status').read()).group(1))"
    )
    out = subprocess.run([sys.executable, "-c", script, str(bomb)], capture_output=True, text=True, cwd=ROOT)
    code, peak_kb = out.stdout.split()
    assert code == "1" and "an image may have at most 16,384 px a side and 50,000,000 pixels" in out.stderr, out.stderr
    assert out.stderr.count("\n") == 1
    assert int(peak_kb) < 300 * 1024
