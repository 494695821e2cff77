"""A character image the user does not name: recognised among the data's, else split by its skeleton."""

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from calligraphy.core.cache import cache_dir
from calligraphy.eval.characters import split_characters
from calligraphy.writing import glyph_gallery
from calligraphy.writing.character import CharacterError, character_strokes
from calligraphy.writing.character_image import iou
from calligraphy.writing.glyph_descriptor import descriptor, moment_normalise, pseudo_2d_normalise
from calligraphy.writing.glyph_gallery import Gallery, cache_key, gallery, glyph, shape, stretched_radical
from calligraphy.writing.recognise import RecognitionConfig, confidence, recognise
from calligraphy.writing.skeleton_graph import skeleton_strokes
from calligraphy.writing.unknown_character import unknown_strokes

FONTS = Path(__file__).parent / "data" / "font_characters"
ROOT = Path(__file__).resolve().parents[1]


def font_glyph(font: str, char: str) -> np.ndarray:
    return cv2.imread(str(FONTS / font / f"{char}.png"), cv2.IMREAD_GRAYSCALE)


# 唱 and 吓: a left 口 that the Noto fonts draw tall and narrow, the data's Kai hand small and high (before
# the stretched radicals and the line-density normalisation, neither was among the shortlist's 10)
@pytest.mark.parametrize(
    ("font", "char"),
    [
        ("noto_sans_sc", "丁"),
        ("noto_serif_sc", "下"),
        ("noto_sans_sc", "佩"),
        ("noto_serif_sc", "唱"),
        ("noto_sans_sc", "吓"),
    ],
)
def test_recognition_reads_the_right_character_of_a_font_glyph(font, char):
    reading = recognise(font_glyph(font, char), ink_is_dark=True)
    assert reading.character == char
    assert reading.strokes is not None and reading.strokes.char == char
    assert len(reading.strokes.types) == len(character_strokes(char).types)


def test_a_data_glyph_is_read_sure_and_takes_the_recognised_path():
    gray = np.where(glyph("永", 160) > 0.5, 20, 235).astype(np.uint8)
    found = unknown_strokes(gray, ink_is_dark=True)
    assert found.path == "recognised" and found.reading.character == "永" and found.reading.confidence >= 0.3


def test_the_skeleton_path_gives_the_stroke_count_on_held_out_data_glyphs():
    """Every 40th test-split character (35): the skeleton's stroke count is within one of the data's for at
    least half of them (measured: 60%), and exact for the simplest."""
    chars = split_characters("test", n=None)[::40]
    close = [abs(len(skeleton_strokes(glyph(c, 128) > 0.5)) - len(character_strokes(c).types)) <= 1 for c in chars]
    assert np.mean(close) >= 0.5
    for simple, count in (("十", 2), ("一", 1)):
        assert len(skeleton_strokes(glyph(simple, 128) > 0.5)) == count


def test_a_corrupt_descriptor_cache_is_said_and_rebuilt(tmp_path, capsys, monkeypatch):
    gallery.cache_clear()
    first = gallery()  # the project's cache, which the suite's readings share (built once)
    gallery.cache_clear()
    (built,) = cache_dir().glob(f"glyph_descriptors_{cache_key()}.npz")
    path = tmp_path / built.name
    path.write_bytes(built.read_bytes()[:1000])  # a copy cut short
    few = first.codes[:40]  # the rebuild draws the first few characters only: the whole gallery takes a minute
    monkeypatch.setattr(glyph_gallery, "data_shapes", lambda: (few, [shape(chr(c)) for c in few]))
    capsys.readouterr()
    again = gallery(str(tmp_path))
    gallery.cache_clear()
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "rebuilding" in err[0] and str(path) in err[0]
    assert np.array_equal(first.features[first.owner < len(few)], again.features)
    assert np.array_equal(first.owner[first.owner < len(few)], again.owner)


def test_a_character_is_as_near_as_the_best_of_its_drawings():
    box = np.zeros((64, 64), np.uint8)
    bar, cross, box[10:54, 10:54] = box.copy(), box.copy(), 1
    box[14:50, 14:50] = 0
    bar[30:34, 8:56] = 1
    cross[30:34, 8:56], cross[8:56, 30:34] = 1, 1
    two = Gallery(
        np.array([ord("a"), ord("b")]), np.stack([descriptor(m) for m in (bar, box, cross)]), np.array([0, 0, 1])
    )
    (read, sim), (other, _) = two.nearest(box, 2)
    assert (read, other) == ("a", "b") and sim == pytest.approx(1.0, abs=1e-5)  # "a"'s second drawing


def test_line_density_normalisation_draws_a_part_narrow_or_wide_alike():
    """A 口 beside a 丨, the 口 a fifth or two fifths of the width: the pseudo-2D normalisation spreads the
    strokes evenly, so the two drawings agree far more than under the moments."""

    def glyph_with(box_right: int) -> np.ndarray:
        m = np.zeros((64, 64), np.float32)
        m[8:56, 4 : box_right + 1] = 1
        m[11:53, 7 : box_right - 2] = 0
        m[4:60, 52:56] = 1
        return m

    narrow, wide = glyph_with(16), glyph_with(30)
    alike = lambda norm: iou(norm(narrow) > 0.5, norm(wide) > 0.5)  # noqa: E731
    assert alike(pseudo_2d_normalise) > alike(moment_normalise) + 0.2


def test_a_short_left_radical_is_drawn_again_stretched_tall():
    data = shape("吓")  # 口 (its first 3 strokes) beside 下
    tall = stretched_radical(data)
    height = lambda points: np.ptp(np.concatenate(points)[:, 1])  # noqa: E731
    outline = lambda strokes: [p for s in strokes for p in s]  # noqa: E731
    assert height(outline(data.outlines[:3])) < 0.7 * height(outline(data.outlines))
    assert height(outline(tall.outlines[:3])) == pytest.approx(0.8 * height(outline(data.outlines)))
    assert height(tall.medians[:3]) > 1.2 * height(data.medians[:3])  # its centre lines stretched with it
    rest = zip(outline(tall.outlines[3:]) + tall.medians[3:], outline(data.outlines[3:]) + data.medians[3:])
    assert all(np.array_equal(a, b) for a, b in rest)  # the 下 as the data draw it
    for none in ("永", "他", "十"):  # no left part; a 亻 already tall; one part
        assert stretched_radical(shape(none)) is None


def test_the_confidence_is_the_score_margin_and_nothing_where_no_candidate_registers():
    config = RecognitionConfig()
    assert confidence([0.9, 0.9], [0.6, 0.6], config) == 0.0  # a tie
    assert confidence([0.9, 0.9 - config.full_margin / 2], [0.6, 0.5], config) == pytest.approx(0.5)
    assert confidence([0.95, 0.5], [0.6, 0.5], config) == 1.0
    assert confidence([0.95, 0.5], [config.min_registration_iou - 0.01, 0.2], config) == 0.0


def side_by_side(*chars: str) -> np.ndarray:
    return np.concatenate([font_glyph("noto_sans_sc", c) for c in chars], axis=1)


@pytest.mark.parametrize(
    ("gray", "message"),
    [
        (np.full((120, 120), 240, np.uint8), "no ink"),
        (side_by_side("丁", "下"), "shows 2 characters"),
        (
            np.where(cv2.circle(np.zeros((200, 200), np.uint8), (100, 100), 70, 1, -1) > 0, 10, 240).astype(np.uint8),
            "neither a character of the data",
        ),
    ],
    ids=["no-ink", "several", "unreadable"],
)
def test_bad_unknown_images_are_refused(gray, message):
    with pytest.raises(CharacterError, match=message):
        unknown_strokes(gray, ink_is_dark=True)


@pytest.mark.parametrize(
    ("gray", "message"),
    [(side_by_side("丁", "下", "丈"), "shows 3 characters"), (np.full((64, 64), 250, np.uint8), "no ink")],
    ids=["several", "no-ink"],
)
def test_write_py_refuses_in_one_error_line_and_writes_nothing(tmp_path, script, gray, message):
    cv2.imwrite(str(tmp_path / "in.png"), gray)
    out = tmp_path / "out"
    proc = script("write.py", f"image={tmp_path / 'in.png'}", f"out={out}")
    lines = [line for line in proc.stderr.splitlines() if not line.startswith("Warp")]
    assert proc.returncode == 1 and len(lines) == 1 and lines[0].startswith("error: ") and message in lines[0]
    assert not out.exists()


def test_write_py_reads_an_unnamed_glyph_and_says_how(tmp_path, script):
    out = tmp_path / "out"
    proc = script("write.py", f"image={FONTS / 'noto_sans_sc' / '丁.png'}", f"out={out}")
    assert proc.returncode == 0, proc.stderr
    said = json.loads(proc.stdout)["recognition"]
    assert said["path"] == "recognised" and said["read"]["character"] == "丁" and said["strokes_found"] == 2
    record = json.loads((out / "waypoints.json").read_text())
    assert record["source"]["recognition"] == said and record["method"] == "refine"
    assert (out / "written.png").is_file()
