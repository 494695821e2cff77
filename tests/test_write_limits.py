"""The bounds of one write (calligraphy/config/limits.py, calligraphy/writing/limits.py): each number a
write is sized by, over its bound, is a WriteError naming the bound, before anything is written."""

from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np
import pytest
from hydra import compose, initialize_config_dir

from calligraphy.writing.character_writer import write_text
from calligraphy.writing.errors import WriteError
from calligraphy.writing.from_config import write_limits
from calligraphy.writing.limits import DEFAULT_LIMITS, WriteLimits, check_writer
from calligraphy.writing.stroke import write_stroke
from envs import WriterConfig

ROOT = Path(__file__).resolve().parents[1]


def refused(match: str, out: Path, **kwargs) -> None:
    with pytest.raises(WriteError, match=match) as e:
        write_text(out_dir=out, **kwargs)
    assert "\n" not in str(e.value) and not out.exists()


def test_each_bound_of_a_character_write_is_named(tmp_path):
    out = tmp_path / "out"
    small = WriteLimits(max_characters=3, max_strokes=4, max_gif_frames=50, max_samples=2_000)
    refused(r"characters of text=: 4, over the limit limits.max_characters=3", out, text="永字八法", limits=small)
    refused(r"strokes of 永: 5, over the limit limits.max_strokes=4", out, text="永", limits=small)
    refused(r"resolution: 1,024, over the limit limits.max_resolution=512", out, text="八", resolution=1024)
    refused(r"frames of 八's writing.gif .*over the limit limits.max_gif_frames=50", out, text="八", limits=small)
    refused(r"limits.max_samples", out, text="八", speed_m_s=0.001, limits=small)


def test_stroke_folders_and_svg_files_are_counted_before_they_are_read(tmp_path):
    folder = tmp_path / "strokes"
    folder.mkdir()
    for i in range(6):
        (folder / f"{i + 1:02d}_j.png").write_bytes(b"not read")  # never decoded: counted first
    out = tmp_path / "out"
    refused(r"holds more than limits.max_strokes=5 files", out, strokes=folder, limits=WriteLimits(max_strokes=5))
    svg = tmp_path / "many.svg"
    paths = "".join(f'<path d="M{i} 0L{i + 1} 9L{i} 9Z"/>' for i in range(70))
    svg.write_text(f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 100 100">{paths}</svg>')
    refused(r"<path> elements of .*: 70, over the limit limits.max_strokes=64", out, strokes=svg)
    refused(
        r"bytes of .*over the limit limits.max_svg_bytes=100", out, strokes=svg, limits=WriteLimits(max_svg_bytes=100)
    )


def test_an_image_and_a_stroke_are_bounded_too(tmp_path):
    image = tmp_path / "stroke.png"
    img = np.full((300, 300), 255, np.uint8)
    cv2.line(img, (40, 150), (260, 140), 0, 20)
    cv2.imwrite(str(image), img)
    with pytest.raises(WriteError, match="an image may have at most 200 px a side"):
        write_stroke(None, image, method="fit", out_dir=tmp_path / "a", limits=WriteLimits(max_image_side_px=200))
    with pytest.raises(WriteError, match="more than the 100 bytes an image may be"):
        write_stroke(None, image, method="fit", out_dir=tmp_path / "b", limits=WriteLimits(max_image_bytes=100))
    with pytest.raises(
        WriteError, match=r"checkpoint RUN: robot.n_waypoints: 100, over the limit limits.max_waypoints=64"
    ):
        check_writer(replace(WriterConfig(), n_waypoints=100), DEFAULT_LIMITS, "checkpoint RUN")
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


def test_write_yaml_takes_the_limits_with_their_defaults_and_checks_them():
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        assert write_limits(compose("write")) == DEFAULT_LIMITS
        assert write_limits(compose("write", overrides=["limits.max_characters=200"])).max_characters == 200
        with pytest.raises(WriteError, match="limits.max_strokes must be an integer >= 1, got 0"):
            write_limits(compose("write", overrides=["limits.max_strokes=0"]))
