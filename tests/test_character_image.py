"""A whole character's image cut into the data's strokes (calligraphy/writing/character_image.py)."""

import json
import runpy
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from calligraphy.eval.__main__ import main as eval_main
from calligraphy.eval.characters import split_characters
from calligraphy.eval.images import chamfer, evaluate_images
from calligraphy.writing.character import CharacterError, character_strokes
from calligraphy.writing.character_image import (
    WORK,
    box_point,
    character_box,
    character_ink,
    character_ink_is_dark,
    image_strokes,
    iou,
    resample_box,
)
from calligraphy.writing.character_writer import write_text
from calligraphy.writing.stroke_methods import RUNLESS_WAYPOINTS
from envs.preprocess import flatten_paper

# a similarity of a data glyph into a photo-sized frame: 4 degrees, 1.1 x, shifted
ANGLE, SCALE, SHIFT, FRAME = np.deg2rad(4.0), 1.1, (40.0, 70.0), (400, 400)
SIMILARITY = np.array(
    [
        [SCALE * np.cos(ANGLE), -SCALE * np.sin(ANGLE), SHIFT[0]],
        [SCALE * np.sin(ANGLE), SCALE * np.cos(ANGLE), SHIFT[1]],
    ]
)


def photographed(char: str, a: np.ndarray = SIMILARITY):
    """The data's glyph of ``char`` (at WORK px) drawn through ``a`` into a grey photo-sized frame,
    dark ink on light paper; and each stroke's outline drawn the same way."""
    masks = character_strokes(char).reference(WORK).numpy()
    strokes = np.stack([cv2.warpAffine(m.astype(np.float32), a, FRAME, flags=cv2.INTER_LINEAR) for m in masks])
    gray = np.where(strokes.max(0) > 0.5, 30, 225).astype(np.uint8)
    return gray, strokes


def in_box(image_px: np.ndarray, box) -> np.ndarray:
    """An image-frame mask resampled into the registration's character box."""
    return resample_box(image_px, box) > 0.5


def test_registration_recovers_a_known_similarity_to_within_a_pixel():
    gray, _ = photographed("永")
    reg = image_strokes(gray, "永", ink_is_dark=True).registration
    for median, own in zip(character_strokes("永").medians(), reg.strokes):
        # the photo's pixel centres of the data glyph's median, through the known similarity
        truth = (median * WORK - 0.5) @ SIMILARITY[:, :2].T + SIMILARITY[:, 2] + 0.5
        for a in (reg.glyph_to_box, own):  # the global affine, and each stroke's own
            assert np.abs(reg.to_image(box_point(median, a)) - truth).max() < 1.0


def test_segmentation_gives_back_the_data_strokes():
    """20 characters of the test split, each photographed through the similarity: every stroke cut from
    the image overlaps the true stroke at IoU >= 0.8, and 0.95 on average."""
    ious = []
    for char in split_characters("test", n=20):
        gray, truth = photographed(char)
        cut = image_strokes(gray, char, ink_is_dark=True)
        ious += [iou(ours, in_box(t, cut.registration.box)) for ours, t in zip(cut.ink, truth)]
    assert min(ious) >= 0.8 and np.mean(ious) >= 0.95, (min(ious), np.mean(ious))


def test_light_ink_on_dark_paper_and_the_box_follow_the_ink():
    gray, _ = photographed("八")
    dark = image_strokes(gray, "八", ink_is_dark=True)
    light = image_strokes(255 - gray, "八", ink_is_dark=False)
    assert all(iou(a, b) > 0.99 for a, b in zip(dark.ink, light.ink))
    glyph = character_strokes("八").reference(WORK).numpy().max(0)
    ink = (gray < 128).astype(np.uint8)
    x0, y0, side = character_box(ink, glyph)
    assert x0 < np.nonzero(ink)[1].min() and x0 + side > np.nonzero(ink)[1].max()


def test_registered_medians_write_the_oracle_in_the_image_box():
    gray, _ = photographed("永")
    cut = image_strokes(gray, "永", ink_is_dark=True)
    wps = cut.oracle(6, 0.01, 0.2)
    assert wps.shape == (5, 6, 3) and bool(((wps >= 0) & (wps <= 1)).all())
    # each stroke's first waypoint lies on its own cut ink
    for stroke, ink in zip(wps.numpy(), cut.ink):
        u, v = (stroke[0, :2] * WORK).astype(int)
        near = ink[max(v - 4, 0) : v + 5, max(u - 4, 0) : u + 5]
        assert near.any()


@pytest.mark.parametrize(
    "gray, message",
    [
        (np.full((200, 200), 240, np.uint8), "no ink"),
        (np.where(np.arange(200)[None, :] < 180, 20, 240).repeat(200, 0).astype(np.uint8), "mostly ink"),
    ],
)
def test_an_image_without_a_character_is_refused(gray, message):
    with pytest.raises(CharacterError, match=message):
        image_strokes(gray, "永", ink_is_dark=True)


# ---- written by write.py ---------------------------------------------------------------------------------
ROOT = Path(__file__).resolve().parents[1]
FONTS = ROOT / "tests" / "data" / "font_characters"
NOTO_SANS = Path("/usr/share/fonts/opentype/noto/NotoSansCJK-Regular.ttc")


def write_py(monkeypatch, capsys, *args):
    """``python write.py ARGS`` as typed (its quoting, Hydra's parser), in this process: (exit code, out, err)."""
    monkeypatch.setattr(sys, "argv", [str(ROOT / "write.py"), *args])
    try:
        runpy.run_path(str(ROOT / "write.py"), run_name="__main__")
        code = 0
    except SystemExit as e:
        code = e.code
    out, err = capsys.readouterr()
    return code, out, err


def test_a_font_glyph_of_a_known_character_is_written_as_it_shows_it(tmp_path, monkeypatch, capsys):
    image = FONTS / "noto_sans_sc" / "丁.png"
    code, out, _ = write_py(
        monkeypatch, capsys, f"image={image}", "character=丁", "method=oracle", f"out={tmp_path / 'o'}"
    )
    summary = json.loads(out)
    assert code == 0 and summary["strokes"] == 2 and summary["written_by"] == {"oracle": 2}
    record = json.loads((tmp_path / "o" / "waypoints.json").read_text())
    assert record["source"]["image"].endswith("丁.png") and record["source"]["registration_iou"] > 0.6
    written = cv2.imread(str(tmp_path / "o" / "written.png"), cv2.IMREAD_GRAYSCALE)
    given = cv2.imread(str(image), cv2.IMREAD_GRAYSCALE)
    assert written.shape == given.shape  # the input's own frame and pixel size
    assert iou(written < 128, given < 128) > 0.5  # the registered medians alone: the floor
    refined = write_text("丁", image=image, method="refine", out_dir=tmp_path / "r", resolution=64)[0]
    assert refined["iou"] > summary["iou"]  # the descent moves the medians onto the image's ink


@pytest.mark.skipif(not NOTO_SANS.exists(), reason="Debian's fonts-noto-cjk is not installed")
def test_text_in_a_font_is_one_out_folder_per_character(tmp_path):
    results = write_text("八丁", font=NOTO_SANS, font_index=2, method="oracle", out_dir=tmp_path, resolution=64)
    assert [r["character"] for r in results] == ["八", "丁"] and all(Path(r["out_dir"]).is_dir() for r in results)
    assert all((Path(r["out_dir"]) / "written.png").is_file() for r in results)


@pytest.mark.parametrize(
    "args, message",
    [
        (["image={blank}", "character=丁"], "no ink"),
        (["image={notimage}", "character=丁"], "not an image"),
        (["image={glyph}", "text=丁八"], "image= shows one character"),
        (["character=丁", "stroke=j"], "stroke= has no effect with character="),
        (["font={font}"], "font= draws the characters of text="),
        (["text=丁𠀀", "font={font}"], "has no glyph for 𠀀"),
        (["font={notimage}", "text=丁"], "not a font file"),
        (["image={glyph}", "character=𠀀"], "not in the built-in data"),
    ],
)
def test_bad_character_inputs_are_one_error_line_and_write_nothing(tmp_path, monkeypatch, capsys, args, message):
    blank = tmp_path / "blank.png"
    cv2.imwrite(str(blank), np.full((64, 64), 240, np.uint8))
    notimage = tmp_path / "notes.txt"
    notimage.write_text("not an image")
    fill = {"blank": blank, "notimage": notimage, "glyph": FONTS / "noto_sans_sc" / "丁.png", "font": NOTO_SANS}
    if "{font}" in "".join(args) and not NOTO_SANS.exists():
        pytest.skip("Debian's fonts-noto-cjk is not installed")
    out = tmp_path / "out"
    code, _, err = write_py(monkeypatch, capsys, *(a.format(**fill) for a in args), "method=oracle", f"out={out}")
    assert code == 1 and message in err and err.count("\n") == 1 and err.startswith("error: "), err
    assert not out.exists()


def test_the_image_evaluation_scores_each_method_on_the_same_cuts(capsys):
    out = evaluate_images(FONTS / "noto_serif_sc", methods=("oracle", "refine"), limit=3, resolution=64)
    assert out["n"] == 3 and set(out["methods"]) == {"oracle", "refine"}
    oracle, refine = out["methods"]["oracle"]["images"], out["methods"]["refine"]["images"]
    assert [r["character"] for r in oracle] == [p.stem for p in sorted((FONTS / "noto_serif_sc").glob("*.png"))[:3]]
    assert all(b["iou"] >= a["iou"] - 1e-3 for a, b in zip(oracle, refine))  # refine never ends below its start
    assert all(0 <= r["chamfer"] < 0.05 for r in oracle + refine)
    assert eval_main(["images", str(FONTS / "noto_serif_sc"), "--method", "nope", "--limit", "1"]) == 1
    assert "error: " in capsys.readouterr().err


def test_a_shipped_writer_sees_the_strokes_at_its_own_size_whatever_the_scores_are_taken_at():
    # the actor takes 32 px crops; the scores are taken at 128 px (a writer fed the score's size failed)
    out = evaluate_images(FONTS / "noto_sans_sc", methods=("policy",), run_dir="best_all_types", limit=2)
    assert out["resolution"] == 128 and out["waypoints"] == 6
    assert all(r["iou"] > 0.5 for r in out["methods"]["policy"]["images"])
    with pytest.raises(ValueError, match="--waypoints 8 sets the methods without a run"):
        evaluate_images(FONTS / "noto_sans_sc", methods=("policy",), run_dir="best_all_types", limit=1, waypoints=8)


@pytest.mark.parametrize(
    "args, message",
    [
        (
            ["character=丁", "waypoints=8"],
            "waypoints=8 sets the methods without a run",
        ),  # method=policy: a shipped writer
        (
            ["character=丁", "method=refine", "checkpoint=best", "waypoints=8"],
            "a trained writer's actor writes its own",
        ),
        (["character=丁", "method=fit", "waypoints=1"], "waypoints must be an integer >= 2"),
        (["character=丁", "method=oracle", "waypoints=65"], "over the limit limits.max_waypoints=64"),
    ],
)
def test_waypoints_are_a_setting_of_the_methods_without_a_run(tmp_path, monkeypatch, capsys, args, message):
    out = tmp_path / "out"
    code, _, err = write_py(monkeypatch, capsys, *args, f"out={out}")
    assert code == 1 and message in err and err.count("\n") == 1 and err.startswith("error: "), err
    assert not out.exists()


def test_a_character_without_a_run_is_written_with_the_runless_waypoints(tmp_path):
    (six,) = write_text("丁", method="oracle", out_dir=tmp_path / "six", waypoints=6, resolution=64, gif_fps=2)
    (default,) = write_text("丁", method="oracle", out_dir=tmp_path / "twelve", resolution=64, gif_fps=2)
    record = json.loads((tmp_path / "twelve" / "waypoints.json").read_text())
    assert {len(s["waypoints"]) for s in record["strokes"]} == {RUNLESS_WAYPOINTS}
    assert default["iou"] > six["iou"] - 0.02  # the registered medians at 12 points write at least as well


PHOTOS = ROOT / "tests" / "data" / "photo_characters"  # tests/data/make_photo_characters.py


def test_photo_like_characters_are_written_close_to_their_true_ink():
    # a scan, a grey sheet, a tilted photo under uneven light and a shadow (each in both fonts)
    out = evaluate_images(PHOTOS, methods=("refine",))
    rows = out["methods"]["refine"]["images"]
    assert len(rows) == 6 and all(r["iou_truth"] > 0.82 for r in rows), rows
    assert out["methods"]["refine"]["iou_truth"]["mean"] > 0.88


def test_the_paper_s_light_is_divided_out_and_clean_paper_is_left_as_it_was():
    glyph = cv2.imread(str(FONTS / "noto_serif_sc" / "丁.png"), cv2.IMREAD_GRAYSCALE)
    assert np.array_equal(flatten_paper(glyph, True), glyph)  # white paper: nothing to divide out
    photo = cv2.imread(str(PHOTOS / "国.jpg"), cv2.IMREAD_GRAYSCALE)  # a shadow and a 45% light fall
    truth = cv2.imread(str(PHOTOS / "truth" / "国.png"), cv2.IMREAD_GRAYSCALE) > 127
    assert character_ink_is_dark(photo) and not character_ink_is_dark(255 - photo)
    otsu = cv2.threshold(photo, 0, 1, cv2.THRESH_BINARY_INV | cv2.THRESH_OTSU)[1] > 0
    ink = character_ink(photo, True) > 0
    assert iou(ink, truth) > 0.85 > iou(otsu, truth) + 0.2  # the shadow is paper, not ink


def test_chamfer_is_zero_for_the_same_ink_and_grows_with_a_shift():
    a = np.zeros((64, 64), np.uint8)
    a[20:40, 30:34] = 1
    assert chamfer(a, a) == 0.0
    # a 4 px bar moved by its width: its pixels lie 4, 3, 2 and 1 px from the other's, both ways
    assert chamfer(a, np.roll(a, 4, axis=1)) == pytest.approx(2.5 / 64, rel=0.02)
