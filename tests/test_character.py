"""Whole characters: strokes in order by a stroke method, the crop frame mapped back to the
character box, a user's stroke folder or SVG file, the outputs, the errors (nothing written), the
evaluation."""

import csv
import json
import runpy
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch
from hydra import compose, initialize_config_dir
from PIL import Image

from calligraphy.data import STROKE_TYPES, StrokeDataset, load_records
from calligraphy.eval.characters import _evaluate, evaluate_characters, gallery_png, split_characters
from calligraphy.writing.character import SvgStrokes, character_strokes, folder_strokes, to_char_box, user_strokes
from calligraphy.writing.character_writer import CHARACTER_OUTPUTS, write_character, write_text
from calligraphy.writing.errors import WriteError
from calligraphy.writing.outputs import JOINTS, WAYPOINTS
from calligraphy.writing.stroke_methods import STROKE_METHODS, resolve_press
from calligraphy.writing.svg import flatten_path, parse_transform, read_svg
from envs import RobotWriter, WriterConfig

ROOT = Path(__file__).resolve().parents[1]
WRITER = WriterConfig()
B = WRITER.brush


def iou(a, b):
    a, b = a >= 0.5, b >= 0.5
    return float((a & b).sum()) / float((a | b).sum())


def stroke_folder(tmp_path: Path, char: str, side: int = 256) -> Path:
    """The data set's strokes of ``char`` as a user's folder: one PNG per stroke, dark ink on paper."""
    strokes = character_strokes(char)
    folder = tmp_path / f"{char}_strokes"
    folder.mkdir()
    for k, (mask, letter) in enumerate(zip(strokes.reference(side).numpy(), strokes.types)):
        assert cv2.imwrite(str(folder / f"{k + 1:02d}_{letter}.png"), (255 * (1 - mask)).astype(np.uint8))
    return folder


def relative(d: str) -> str:
    """An absolute M L Q C Z outline (the data's form) in relative commands, commas between pairs and
    the command letter left out where it repeats: the same outline as a font editor may write it."""
    parts, cur, start, last = [], np.zeros(2), np.zeros(2), None
    for cmd, args in __import__("re").findall(r"([MLQCZ])([^MLQCZ]*)", d):
        pts = np.array(args.split(), float).reshape(-1, 2)
        if cmd == "Z":
            parts.append("z")
            cur, last = start, None
            continue
        rel = pts - cur
        letter = "" if cmd.lower() == last else cmd.lower()
        parts.append(letter + " ".join(f"{x:g},{y:g}" for x, y in rel))
        cur, last = pts[-1], cmd.lower()
        if cmd == "M":
            start, last = cur, None
    return " ".join(parts)


def char_svg(tmp_path: Path, char: str, typed_by: str = "id", shuffle: bool = False) -> Path:
    """The data set's outlines of ``char`` as a user's SVG file, as hanzi-writer draws them (a 1024 box,
    y up, top edge 900), here in a 512 px viewBox through a matrix; every second stroke in relative
    commands.  ``typed_by``: ids <order>_<type>, or data-type with the Chinese names (document order)."""
    strokes, recs = character_strokes(char), load_records()
    paths = []
    for k, (i, letter) in enumerate(zip(strokes.record_indices.tolist(), strokes.types)):
        d = recs.path(i) if k % 2 == 0 else relative(recs.path(i))
        typ = (
            f'id="{k + 1:02d}_{letter}"'
            if typed_by == "id"
            else f'id="stroke-{k}" data-type="{STROKE_TYPES[letter].name}"'
        )
        paths.append(f'    <path {typ} d="{d}"/>')
    if shuffle:
        paths = paths[1::2] + paths[::2]
    file = tmp_path / f"{char}.svg"
    file.write_text(
        '<?xml version="1.0" encoding="UTF-8"?>\n<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 512 512">\n'
        '  <g transform="matrix(0.5,0,0,0.5,0,0)"><g transform="scale(1, -1) translate(0 -900)">\n'
        + "\n".join(paths)
        + "\n  </g></g>\n</svg>\n",
        encoding="utf-8",
    )
    return file


def nothing_written(out: Path) -> bool:
    return not out.exists() and not list(out.parent.glob(f".{out.name}.*"))


# ---- the crop frame back to the character box ------------------------------------------------------
def test_a_crop_frame_stroke_mapped_back_lands_on_its_reference_place():
    strokes = character_strokes("永")
    crop = StrokeDataset(classes="all", normalisation="crop", record_indices=strokes.record_indices)
    crop_wps = crop.oracle_waypoints(6, B.r_min, B.r_max)  # what an actor trained on the crop frame would aim for
    _, transforms = strokes.crop(32)
    mapped, outside = resolve_press(crop_wps, transforms, WRITER)
    truth = strokes.oracle(6, B.r_min, B.r_max)  # the same medians and widths measured in the character box
    assert (
        transforms[:, 0].min() > 1.1 and transforms[:, 0].max() > 5
    )  # the crop frame blows strokes up: the mapping matters
    assert torch.allclose(mapped[..., :2], truth[..., :2], atol=1e-4)
    inside = (truth[..., 2] > 0) & (truth[..., 2] < 1)
    # the press re-solved through the width law: the width on paper is the character's, not the crop's
    # (the half-width is read from rasters of either frame: equal to within a pixel or so of 128)
    error = (B.radius(mapped[..., 2]) - B.radius(truth[..., 2]))[inside].abs()
    kept = (B.radius(crop_wps[..., 2]) - B.radius(truth[..., 2]))[inside].abs()  # the crop's press kept as it was
    assert error.mean() < 0.004 and error.max() < 0.015 and kept.mean() > 5 * error.mean()
    assert (truth[..., 2][outside] < 0.05).all()  # flagged only where the character itself is thinner than the brush
    written = RobotWriter(WriterConfig(resolution=64)).write(mapped.reshape(len(mapped), -1)).image[:, 0]
    reference = strokes.reference(64)
    assert min(iou(w, r) for w, r in zip(written, reference)) > 0.6
    # a press the character cannot take: the thinnest crop-frame width is thinner than the brush on paper
    thin = crop_wps.clone()
    thin[..., 2] = 0.0
    clamped, outside = resolve_press(thin, transforms, WRITER)
    assert outside.all() and (clamped[..., 2] == 0).all()


def test_a_stroke_folder_crop_maps_back_as_the_data_does(tmp_path):
    data = character_strokes("永")
    user = folder_strokes(stroke_folder(tmp_path, "永"))
    assert user.types == data.types == ["k", "r", "e", "s", "l"]
    crop = StrokeDataset(classes="all", normalisation="crop", record_indices=data.record_indices)
    medians = crop.oracle_waypoints(6, B.r_min, B.r_max)
    _, t_user = user.crop(32)
    back = to_char_box(medians.double(), t_user)[..., :2]
    truth = data.oracle(6, B.r_min, B.r_max)[..., :2].double()
    assert (back - truth).abs().max() < 3 / 256  # the raster's bounding box, within a few pixels


# ---- the outputs -----------------------------------------------------------------------------------
def test_write_character_writes_one_trajectory_and_four_files(tmp_path):
    out = tmp_path / "yong"
    result = write_character("永", method="oracle", out_dir=out, resolution=64, gif_fps=10)
    assert sorted(p.name for p in out.iterdir()) == sorted(CHARACTER_OUTPUTS)
    record = json.loads((out / WAYPOINTS).read_text())
    assert [s["type"]["letter"] for s in record["strokes"]] == character_strokes("永").types
    assert [s["order"] for s in record["strokes"]] == [1, 2, 3, 4, 5] and result["iou"] == record["written"][
        "iou"
    ] > 0.7
    starts = [s["written_s"][0] for s in record["strokes"]]
    assert starts == sorted(starts)
    with open(out / JOINTS) as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0]) == ["t_s", "j1_rad", "j2_rad", "j3_rad", "j4_rad", "tip_x_m", "tip_y_m", "tip_z_m", "pen"]
    pen = np.array([int(r["pen"]) for r in rows])
    z = np.array([float(r["tip_z_m"]) for r in rows])
    assert (np.diff(np.concatenate([[0], pen])) == 1).sum() == 5  # five times on the paper, in one trajectory
    assert (z[pen == 0] > 0).all()
    gif = Image.open(out / "writing.gif")
    assert gif.n_frames > 20 and gif.size == (192, 192)
    preview = cv2.imread(str(out / "preview.png"))
    assert preview.shape[0] == 384 and preview.shape[1] > 2 * 384


def test_a_user_folder_is_written_by_the_policy(tiny_run, tmp_path):
    folder = stroke_folder(tmp_path, "八")  # 撇 and 捺: both among the tiny run's six classes
    out = tmp_path / "ba"
    result = write_character(
        strokes=folder, method="policy", checkpoint=tiny_run, out_dir=out, resolution=64, gif_fps=5
    )
    assert sorted(p.name for p in out.iterdir()) == sorted(CHARACTER_OUTPUTS)
    record = json.loads((out / WAYPOINTS).read_text())
    assert [s["by"] for s in record["strokes"]] == ["policy", "policy"] and result["written_by"] == {"policy": 2}
    assert record["source"] == str(folder.resolve()) and record["run"]["run_dir"] == str(tiny_run.resolve())
    # a type the run does not write (永's 横折钩): the oracle writes it and says so, or it is an error
    result = write_character(
        "永", method="policy", checkpoint=tiny_run, out_dir=tmp_path / "yong", resolution=64, gif_fps=5
    )
    assert result["written_by"] == {"oracle": 1, "policy": 4}
    with pytest.raises(WriteError, match="stroke 2 of 永 is of type r, which the run does not write"):
        write_character("永", method="policy", checkpoint=tiny_run, fallback="error", out_dir=tmp_path / "no")
    assert nothing_written(tmp_path / "no")
    with pytest.raises(
        WriteError, match="stroke 2 of 永_strokes is of type r.*a stroke folder has no oracle to fall back on"
    ):
        write_character(
            strokes=stroke_folder(tmp_path, "永"), method="policy", checkpoint=tiny_run, out_dir=tmp_path / "folder"
        )
    assert nothing_written(tmp_path / "folder")


# ---- the errors ------------------------------------------------------------------------------------
def test_a_character_the_data_lacks_is_an_error_naming_it(tmp_path, monkeypatch, capsys):
    # the command line as typed, run as `python write.py` runs (its quoting, Hydra's parser), in this process
    monkeypatch.setattr(sys, "argv", [str(ROOT / "write.py"), "character=𠀀", "method=oracle", f"out={tmp_path / 'x'}"])
    with pytest.raises(SystemExit) as exit_:
        runpy.run_path(str(ROOT / "write.py"), run_name="__main__")
    err = capsys.readouterr().err
    assert exit_.value.code == 1
    assert "error: the character 𠀀 (U+20000) is not in the built-in data" in err and "strokes=<folder>" in err
    assert nothing_written(tmp_path / "x")
    with pytest.raises(WriteError, match="永字𠀀|𠀀"):  # one bad character in a text: none of it is written
        write_text("永𠀀", method="oracle", out_dir=tmp_path / "text")
    assert nothing_written(tmp_path / "text")


@pytest.mark.parametrize(
    "kind, message",
    [
        ("empty", "is empty"),
        ("unknown_type", "unknown stroke class 'zz'"),
        ("unreadable", "not a readable image"),
        ("misnamed", "is not named <order>_<type>"),
        ("sizes", "must show the same character box"),
    ],
)
def test_bad_stroke_folders_are_errors_and_write_nothing(tmp_path, kind, message):
    folder = tmp_path / "strokes"
    folder.mkdir()
    ink = np.full((64, 64), 255, np.uint8)
    cv2.line(ink, (10, 30), (50, 30), 0, 5)
    if kind != "empty":
        cv2.imwrite(str(folder / "01_j.png"), ink)
    if kind == "unknown_type":
        cv2.imwrite(str(folder / "02_zz.png"), ink)
    if kind == "unreadable":
        (folder / "02_s.png").write_bytes(b"not a png at all")
    if kind == "misnamed":
        cv2.imwrite(str(folder / "second.png"), ink)
    if kind == "sizes":
        cv2.imwrite(str(folder / "02_s.png"), cv2.resize(ink, (80, 80)))
    out = tmp_path / "out"
    with pytest.raises(WriteError, match=message):
        write_character(strokes=folder, method="oracle", out_dir=out)
    assert nothing_written(out)


def test_a_stroke_folder_has_no_oracle_and_methods_are_registered(tmp_path):
    with pytest.raises(WriteError, match="no medians.*method=policy"):
        write_character(strokes=stroke_folder(tmp_path, "八"), method="oracle", out_dir=tmp_path / "o")
    assert nothing_written(tmp_path / "o")
    assert {"oracle", "policy"} <= set(STROKE_METHODS)
    with pytest.raises(WriteError, match="unknown method 'nope'"):
        write_character("永", method="nope", out_dir=tmp_path / "n")


# ---- a user's SVG file ----------------------------------------------------------------------------
@pytest.mark.parametrize("typed_by, shuffle", [("id", True), ("data-type", False)])
def test_an_svg_file_of_a_characters_outlines_gives_the_datas_strokes(tmp_path, typed_by, shuffle):
    data = character_strokes("永")
    user = user_strokes(char_svg(tmp_path, "永", typed_by, shuffle))
    assert isinstance(user, SvgStrokes) and user.types == data.types and user.name == "永"
    assert user.ink.shape == (5, 256, 256) and [f.name for f in user.files][:2] == (
        ["永.svg#3", "永.svg#1"] if shuffle else ["永.svg#1", "永.svg#2"]
    )
    for resolution in (64, 128):
        ours, theirs = user.reference(resolution), data.reference(resolution)
        assert min(iou(a, b) for a, b in zip(ours, theirs)) > 0.95
    assert min(iou(a, b) for a, b in zip(torch.from_numpy(user.ink), data.reference(256))) > 0.95
    (ci, ct), (di, dt) = user.crop(32), data.crop(32)  # the crop frame, as the data set's
    assert ct.shape == dt.shape and torch.allclose(ct, dt, atol=1e-9) and min(iou(a, b) for a, b in zip(ci, di)) > 0.95


def test_svg_path_data_and_transforms_in_all_their_forms():
    square = flatten_path("M 10 10 H 50 V 50 H 10 Z")
    for d in (
        "m10,10h40v40h-40z",
        "M10 10L50 10 50 50 10 50z",
        "M 10,10 l 40,0 0,40 -40,0 Z",
        "M10-0 0 0 m10 10 40 0V50H10",
    ):
        got = flatten_path(d)
        assert len(got) == 1 and np.allclose(got[0], square[0]), d
    q = flatten_path("M0 0 Q 10 20 20 0 T 40 0 Z")[0]
    assert np.allclose(q, flatten_path("M0 0 Q 10 20 20 0 Q 30 -20 40 0 Z")[0]) and len(q) == 1 + 2 * 16
    c = flatten_path("m0 0 c 0 10 10 10 10 0 s 10 -10 10 0 z")[0]
    assert np.allclose(c, flatten_path("M0 0 C 0 10 10 10 10 0 C 10 -10 20 -10 20 0 Z")[0])
    two = flatten_path("M0 0 L1 0 1 1 Z M5 5 L6 5 6 6 z l 1 0 0 1")  # a subpath after z starts at its start
    assert [p.tolist() for p in two] == [[[0, 0], [1, 0], [1, 1]], [[5, 5], [6, 5], [6, 6]], [[5, 5], [6, 5], [6, 6]]]
    m = parse_transform("translate(10) scale(2,3), matrix(1 0 0 1 5 -5)")
    assert np.allclose(m @ [1, 1, 1], [10 + 2 * 6, 3 * -4, 1])
    assert np.allclose(parse_transform("scale(2)") @ [1, 1, 1], [2, 2, 1])


def test_an_svg_box_that_is_not_square_is_centred_and_undrawn_paths_are_not_strokes(tmp_path):
    file = tmp_path / "wide.svg"
    file.write_text(
        '<svg xmlns="http://www.w3.org/2000/svg" width="200" height="100">'
        '<defs><path id="guide" d="M0 0 H 200 V 100 Z"/></defs>'
        '<g fill="none"><path d="M0 50 H 200 V 60 H 0 Z"/></g>'
        '<g transform="translate(100, 0)"><path id="1_h" fill="black" d="M -100 0 H 100 V 100 H -100 Z"/></g></svg>'
    )
    (path,) = read_svg(file)
    assert path.index == 3 and path.label == "path 3 (id '1_h')"
    assert np.allclose(path.polys[0].min(0), [0, 0.25]) and np.allclose(path.polys[0].max(0), [1, 0.75])
    mask = user_strokes(file).ink[0]
    rows = np.nonzero(mask.any(1))[0]
    assert mask.all(1).sum() == 128 and (rows.min(), rows.max()) == (64, 191)


def test_write_py_writes_a_character_and_prints_its_summary(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(
        sys,
        "argv",
        [
            str(ROOT / "write.py"),
            "character=永",
            "method=oracle",
            "resolution=64",
            "gif_fps=2",
            f"out={tmp_path / 'yong'}",
        ],
    )
    runpy.run_path(str(ROOT / "write.py"), run_name="__main__")
    summary = json.loads(capsys.readouterr().out)
    assert summary["character"] == "永" and summary["written_by"] == {"oracle": 5}
    assert sorted(p.name for p in (tmp_path / "yong").iterdir()) == sorted(CHARACTER_OUTPUTS)


def test_an_svg_file_is_written_by_the_fitter(tmp_path, monkeypatch):
    file = char_svg(tmp_path, "八")
    monkeypatch.chdir(tmp_path)
    result = write_character(strokes=file, method="fit", resolution=64, gif_fps=5)
    out = tmp_path / "八_write"  # named by the file's stem
    assert Path(result["out_dir"]) == Path("八_write") and sorted(p.name for p in out.iterdir()) == sorted(
        CHARACTER_OUTPUTS
    )
    record = json.loads((out / WAYPOINTS).read_text())
    assert (
        record["source"] == str(file.resolve())
        and [s["type"]["letter"] for s in record["strokes"]] == character_strokes("八").types
    )
    assert result["written_by"] == {"fit": 2} and result["iou"] > 0.8


SVG = '<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 100 100">{}</svg>'
LINE = 'd="M 10 40 H 90 V 50 H 10 Z"'


@pytest.mark.parametrize(
    "kind, text, message",
    [
        (
            "no_type",
            SVG.format(f'<path data-type="h" {LINE}/><path id="second" {LINE}/>'),
            r"path 2 \(id 'second'\) has no stroke type: give it data-type=\"k\"",
        ),
        (
            "unknown_type",
            SVG.format(f'<path data-type="zz" {LINE}/>'),
            r"path 1 \(no id\), its data-type: unknown stroke class 'zz'",
        ),
        (
            "arc",
            SVG.format(f'<path id="1_h" {LINE}/><path id="2_d" d="M 10 10 A 5 5 0 0 1 20 20 Z"/>'),
            r"path 2 \(id '2_d'\): it uses an arc \(A or a\)",
        ),
        ("empty", "", "is empty"),
        ("no_paths", SVG.format('<rect width="10" height="10"/>'), "holds no <path> to write"),
        ("bad_xml", '<svg viewBox="0 0 100 100"><path d="M 0 0 L 1 1 Z"></svg>', "is not valid XML"),
        ("missing", None, "does not exist"),
        ("outside", SVG.format('<path id="1_h" d="M 200 200 H 300 V 300 Z"/>'), r"path 1 \(id '1_h'\) covers no pixel"),
        ("same_order", SVG.format(f'<path id="1_h" {LINE}/><path id="1_s" {LINE}/>'), "same order number 1"),
        ("some_numbered", SVG.format(f'<path id="1_h" {LINE}/><path data-type="s" {LINE}/>'), "number every path"),
        (
            "no_box",
            f'<svg xmlns="http://www.w3.org/2000/svg" width="10cm" height="10cm"><path data-type="h" {LINE}/></svg>',
            "has no viewBox",
        ),
        ("bad_path", SVG.format('<path data-type="h" d="M 10 10 L 20 Z"/>'), r"path 1 \(no id\): L needs 2 numbers"),
    ],
)
def test_bad_svg_files_are_errors_naming_the_problem_and_write_nothing(tmp_path, kind, text, message):
    file = tmp_path / "char.svg"
    if text is not None:
        file.write_text(text)
    out = tmp_path / "out"
    with pytest.raises(WriteError, match=message):
        write_character(strokes=file, method="fit", out_dir=out)
    assert nothing_written(out)


# ---- the evaluation and the all-types data --------------------------------------------------------
def test_character_evaluation_agrees_with_the_writer(tmp_path):
    chars = split_characters("test", 3)
    assert chars == sorted(chars) and len(chars) == 3
    out = evaluate_characters("oracle", n=3)
    assert [r["char"] for r in out["characters"]] == chars and out["written_by"] == {"oracle": out["strokes"]}
    for row in out["characters"]:
        written = write_character(
            row["char"], method="oracle", out_dir=tmp_path / row["code"], resolution=64, gif_fps=2
        )
        assert written["iou"] == pytest.approx(row["iou_64"], abs=1e-4)
        assert written["stroke_iou_in_order"] == pytest.approx(row["stroke_iou_64"], abs=1e-4)
    assert 0.5 < out["overall"]["iou_64"] <= 1 and set(out["overall"]) == {
        "iou_64",
        "stroke_iou_64",
        "iou_128",
        "stroke_iou_128",
    }


def test_all_types_data_covers_every_type_with_enough_strokes():
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        cfg = compose("config", overrides=["data=all_types"])
    counts = load_records().counts()
    assert set(cfg.data.classes) == {k for k, n in counts.items() if n >= 100}
    assert set(STROKE_TYPES) - set(cfg.data.classes) == {"q", "v", "x"}


def test_a_runs_character_scores_come_with_the_oracle_ceiling_and_a_gallery(tiny_run):
    out, scores = _evaluate("policy", tiny_run, "test", 2, (64,), "cpu", "oracle", 1024)
    assert list(out["ceilings"]) == ["oracle"] and set(scores) == {"policy", "oracle"}
    assert out["ceilings"]["oracle"]["iou_64"] == pytest.approx(
        evaluate_characters("oracle", n=2, resolutions=(64,), waypoints=out["waypoints"])["overall"]["iou_64"]
    )
    gallery = cv2.imdecode(np.frombuffer(gallery_png(scores, 64), np.uint8), cv2.IMREAD_GRAYSCALE)
    assert gallery.shape == (
        2 * (2 * (64 + 2) + 2),
        2 * (3 * (64 + 2) + 2),
    )  # 2 characters x (reference | oracle | policy), x2
    oracle_panel = gallery[4:132:2, 136:264:2]
    assert np.array_equal(oracle_panel < 128, scores["oracle"][64]["written"][0].numpy() >= 0.5)


def test_the_fitter_as_a_ceiling_beside_the_policy_and_in_the_gallery(tiny_run):
    """--ceilings oracle,fit: the report's gallery, reference | oracle | fit | policy, per character."""
    out, scores = _evaluate("policy", tiny_run, "test", 1, (64,), "cpu", "oracle", 1024, ("oracle", "fit"))
    assert set(out["ceilings"]) == {"oracle", "fit"} and set(scores) == {"policy", "oracle", "fit"}
    assert out["ceilings"]["fit"]["iou_64"] > out["ceilings"]["oracle"]["iou_64"]
    gallery = cv2.imdecode(np.frombuffer(gallery_png(scores, 64), np.uint8), cv2.IMREAD_GRAYSCALE)
    assert gallery.shape[1] == 2 * (4 * (64 + 2) + 2)  # reference | oracle | fit | policy, x2
    fit_panel = gallery[4:132:2, 268:396:2]
    assert np.array_equal(fit_panel < 128, scores["fit"][64]["written"][0].numpy() >= 0.5)
    with pytest.raises(ValueError, match="needs no run"):
        _evaluate("oracle", None, "test", 1, (64,), "cpu", "oracle", 1024, ("policy",))


def test_fit_method_writes_a_character_without_a_run(tmp_path):
    """method=fit: each stroke fitted in the crop frame, mapped back to its place in the box."""
    from calligraphy.writing.character_writer import write_character

    out = write_character("永", method="fit", out_dir=tmp_path / "yong")
    oracle = write_character("永", method="oracle", out_dir=tmp_path / "yong_oracle")
    assert out["written_by"] == {"fit": 5} and out["iou"] > oracle["iou"] + 0.05
