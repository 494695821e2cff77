"""``python -m calligraphy.eval images FOLDER --method oracle|fit|policy|refine [--run RUN] --json``: whole-character images written.

Each image of FOLDER is one character, named by it (``永.png``; the test sets of
``tests/data/font_characters/`` are made so).  The data's decomposition of that character is registered to
the image and the image's ink cut into its strokes (``calligraphy.writing.character_image``); the method
writes each stroke; the robot writes them all.  Per character, in the image's own character box at
``--resolution`` px:

* ``iou``: the written ink (every stroke, in union) against the image's ink;
* ``chamfer``: the mean distance of each ink's pixels to the other's nearest, averaged both ways, as a
  share of the box's side (CalliRewrite's measure of a written character against its image);
* ``stroke_iou``: each written stroke against the image's ink cut for it, in order, averaged;
* ``seconds``: the whole of it, reading the image to the written strokes.

The ``oracle`` method writes the data's medians as registered, with no learning: the floor of the
known-character path.

``--unknown`` takes the path of a character the user does not name (``calligraphy.writing.unknown_character``):
each image is read without its name, and besides the scores above, per image the path taken, the character
read and its confidence, the strokes found against the data's count of the named character; over the
images ``recognition`` (the share read right), ``read_or_count`` (read right, or on the skeleton path a
stroke count within 1 of the true one) and ``stroke_count_ratio`` (found over true, CalliRewrite's measure).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np
import torch

from calligraphy.config.values import make_writer_config
from calligraphy.core.image_file import IMAGE_SUFFIXES
from calligraphy.core.run_files import RunFolderError
from calligraphy.core.stats import mean_ci
from calligraphy.eval.image_gallery import gallery_png
from calligraphy.nets.writers import load_policy
from calligraphy.writing.character import CharacterError, character_strokes
from calligraphy.writing.character_image import ImageStrokes, character_ink_is_dark, image_strokes, in_image_frame, iou
from calligraphy.writing.image_input import read_stroke_image
from calligraphy.writing.refusal import trained_writer_waypoints
from calligraphy.writing.stroke_methods import STROKE_METHODS, MethodContext, make_stroke_method, runless_writer
from calligraphy.writing.unknown_character import unknown_strokes
from envs import RobotWriter, WriterConfig

RESOLUTION = 128  # px of the character box the scores are taken in: the test sets' glyph size


def chamfer(a: np.ndarray, b: np.ndarray) -> float:
    """Symmetric mean nearest-pixel distance between two {0, 1} masks, as a share of the side."""
    if not a.any() or not b.any():
        return 1.0
    to_a = cv2.distanceTransform((a == 0).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    to_b = cv2.distanceTransform((b == 0).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    return float((to_b[a > 0].mean() + to_a[b > 0].mean()) / 2 / a.shape[0])


def cut_image(path: Path, unknown: bool = False):
    """One character image cut into its strokes (named by its file, or read from it), and the seconds it took."""
    start = time.perf_counter()
    gray = read_stroke_image(path)
    if unknown:
        found = unknown_strokes(gray, character_ink_is_dark(gray), source=path)
        strokes = replace(found.strokes, found=found.record())
    else:
        strokes = image_strokes(gray, path.stem, character_ink_is_dark(gray), source=path)
    return strokes, time.perf_counter() - start


def reading_scores(files: list[Path], cuts) -> dict:
    """How the unknown-character path read each image against its name."""
    rows = []
    for path, cut in zip(files, cuts):
        true = len(character_strokes(path.stem).types)
        found, read = cut.found, cut.found["read"]
        right = found["path"] == "recognised" and read["character"] == path.stem
        rows.append(
            {
                "character": path.stem,
                "path": found["path"],
                "read": read["character"],
                "confidence": read["confidence"],
                "strokes_found": found["strokes_found"],
                "strokes_true": true,
                "read_right": right,
                "read_or_count": right or (found["path"] == "skeleton" and abs(found["strokes_found"] - true) <= 1),
            }
        )
    share = lambda key: round(float(np.mean([r[key] for r in rows])), 4)  # noqa: E731
    return {
        "recognition": share("read_right"),
        "read_or_count": share("read_or_count"),
        "recognised_path": round(float(np.mean([r["path"] == "recognised" for r in rows])), 4),
        "stroke_count_ratio": mean_ci([r["strokes_found"] / r["strokes_true"] for r in rows]),
        "images": rows,
    }


def plan_together(cuts: list, method):
    """Every character's strokes planned in one batch (the fitter and the actor take a batch; the oracle
    reads each stroke's own registered median), split back into characters."""
    together = ImageStrokes(
        Path("images"),
        [f for c in cuts for f in c.files],
        [t for c in cuts for t in c.types],
        np.concatenate([c.ink for c in cuts]),
        medians=[m for c in cuts for m in c.medians],
    )
    waypoints = method.plan(together).waypoints
    return list(waypoints.split([len(c.types) for c in cuts]))


def written_strokes(waypoints: torch.Tensor, writer: WriterConfig) -> np.ndarray:
    """(K, R, R) {0, 1}: each stroke as the robot writes it in the character box."""
    k, n = waypoints.shape[:2]
    written = RobotWriter(writer, seed=0).write(waypoints.reshape(k, 3 * n), check=False).image[:, 0]
    return (written.cpu().numpy() >= 0.5).astype(np.uint8)


def score(strokes, written: np.ndarray, writer: WriterConfig) -> dict:
    """One character's written strokes (``written_strokes``) against its image's ink, in the image's character box."""
    k = len(written)
    target = (strokes.reference(writer.resolution).numpy() >= 0.5).astype(np.uint8)
    truth = truth_of(strokes)
    return {
        "character": strokes.char,
        "strokes": k,
        "iou": round(iou(written.max(0), target.max(0)), 4),
        "chamfer": round(chamfer(written.max(0), target.max(0)), 5),
        "stroke_iou": round(float(np.mean([iou(w, t) for w, t in zip(written, target)])), 4),
        "registration_iou": round(strokes.registration.iou, 4),
        **({} if truth is None else {"iou_truth": round(iou(in_image_frame(written.max(0), strokes) < 128, truth), 4)}),
    }


def truth_of(strokes) -> np.ndarray | None:
    """The image's true ink where its folder has it (``truth/<character>.png``, 255 ink, in the image's
    frame: a photo-like fixture's glyph before light and noise), else None."""
    path = Path(strokes.folder)
    truth = path.parent / "truth" / f"{path.stem}.png"
    if not truth.is_file():
        return None
    mask = cv2.imread(str(truth), cv2.IMREAD_GRAYSCALE)
    if mask is None or mask.shape != tuple(strokes.image_shape):
        raise ValueError(
            f"{truth} is not a mask of {path.name}'s size {strokes.image_shape[1]}x{strokes.image_shape[0]}"
        )
    return mask > 127


def character_images(folder) -> list[Path]:
    """The images of ``folder`` named by their character (``永.png``), in code-point order."""
    folder = Path(folder)
    if not folder.is_dir():
        raise ValueError(f"{folder} is not a folder of character images")
    files = sorted(p for p in folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES and len(p.stem) == 1)
    if not files:
        raise ValueError(f"{folder} holds no character image named by its character (e.g. 永.png)")
    return files


def method_scores(cuts, cut_seconds, planner, writer: WriterConfig) -> dict:
    """One method on every cut image: per image its scores (seconds: the cut, its share of the batch's
    plan, and its write), and their means with 95% intervals."""
    start = time.perf_counter()
    plans = plan_together(list(cuts), planner)
    plan_seconds = (time.perf_counter() - start) / len(cuts)  # the batch's time, shared
    rows, unions = [], []
    for strokes, waypoints, cut_s in zip(cuts, plans, cut_seconds):
        start = time.perf_counter()
        written = written_strokes(waypoints, writer)
        row = score(strokes, written, writer)
        rows.append({**row, "seconds": round(cut_s + plan_seconds + time.perf_counter() - start, 3)})
        unions.append(written.max(0))
    keys = SCORES + (("iou_truth",) if all("iou_truth" in r for r in rows) else ())
    return {**{key: mean_ci([r[key] for r in rows]) for key in keys}, "images": rows}, unions


SCORES = ("iou", "chamfer", "stroke_iou", "seconds")


def evaluate_images(
    folder,
    methods=("oracle",),
    run_dir=None,
    resolution: int = RESOLUTION,
    limit=None,
    device="cpu",
    unknown=False,
    waypoints: int | None = None,
    gallery: str | Path | None = None,
) -> dict:
    """Every character image of ``folder`` cut once and written by each of ``methods``; without a run,
    ``waypoints`` a stroke (None: ``RUNLESS_WAYPOINTS``), as write.py writes them; ``gallery``: a PNG of
    each input beside each method's writing (``calligraphy.eval.image_gallery``)."""
    files = character_images(folder)[:limit]
    if run_dir is not None and waypoints is not None:
        raise ValueError(trained_writer_waypoints(f"--waypoints {waypoints}", "--waypoints"))
    policy = load_policy(run_dir, device) if run_dir is not None else None
    writer = make_writer_config(policy.cfg.robot) if policy is not None else runless_writer(waypoints)
    writer = replace(writer, resolution=int(resolution), on_unreachable="clamp")
    ctx = MethodContext(writer, policy, "oracle", device=str(device))
    planners = {m: make_stroke_method(m, ctx) for m in methods}  # every method checked before any work
    cuts, cut_seconds = zip(*(cut_image(p, unknown) for p in files))
    scored = {m: method_scores(cuts, cut_seconds, planner, writer) for m, planner in planners.items()}
    if gallery is not None:
        Path(gallery).write_bytes(gallery_png(files, list(cuts), {m: unions for m, (_, unions) in scored.items()}))
    return {
        "folder": str(folder),
        **({"unknown": reading_scores(files, cuts)} if unknown else {}),
        "run": None if run_dir is None else str(run_dir),
        "n": len(cuts),
        "resolution": resolution,
        "waypoints": writer.n_waypoints,
        "methods": {m: scores for m, (scores, _) in scored.items()},
        **({"gallery": {"file": str(gallery), "columns": " | ".join(["input", *methods])}} if gallery else {}),
    }


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m calligraphy.eval images", description=__doc__)
    p.add_argument("folder", help="a folder of character images, each named by its character (永.png)")
    p.add_argument("--method", default="oracle", help=f"one or several (a comma list) of {', '.join(STROKE_METHODS)}")
    p.add_argument("--run", default=None, help="a run folder (method=policy)")
    p.add_argument("--resolution", type=int, default=RESOLUTION)
    p.add_argument("--limit", type=int, default=None, help="the first N images only")
    p.add_argument("--device", default="cpu")
    p.add_argument(
        "--waypoints", type=int, default=None, help="a stroke's waypoints without --run (default: write.py's)"
    )
    p.add_argument("--unknown", action="store_true", help="read each image's character (not told it): the unknown path")
    p.add_argument("--gallery", default=None, help="write a PNG: per image its input | each method's writing")
    p.add_argument("--json", action="store_true")
    a = p.parse_args(argv)
    try:
        out = evaluate_images(
            a.folder, a.method.split(","), a.run, a.resolution, a.limit, a.device, a.unknown, a.waypoints, a.gallery
        )
    except (ValueError, OSError, CharacterError, RunFolderError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    if a.json:
        print(json.dumps(out, indent=1, ensure_ascii=False))
    else:
        if a.unknown:
            u = out["unknown"]
            print(
                f"read right {u['recognition']:.3f}, read or stroke count within 1 {u['read_or_count']:.3f}, "
                f"stroke-count ratio {u['stroke_count_ratio']['mean']:.3f}"
            )
        for method, scores in out["methods"].items():
            cells = [
                f"{k} {scores[k]['mean']:.4g} ± {scores[k]['half_width']:.2g}"
                for k in SCORES + ("iou_truth",)
                if k in scores
            ]
            print(f"{method}: " + ", ".join(cells) + f" (95% intervals, {out['n']} characters)")
    return 0
