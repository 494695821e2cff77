"""Character evaluation: write whole characters stroke by stroke and compare with the reference glyph.

``python -m calligraphy.eval characters RUN --split test --n 200 --json`` (or ``--method oracle``
with no run): the first ``n`` characters of the split in code-point order, each stroke planned by
the stroke method (``calligraphy.writing.stroke_methods``), written by the robot in the character box and
overlaid; per character and overall, at each resolution:

* ``iou``: the written character (union of its written strokes) against the reference glyph (the
  union of its strokes' outlines, each rasterised as the data set rasterises a stroke);
* ``stroke_iou``: the stroke-order-aware score, the mean over strokes of the IoU of the k-th
  written stroke against the k-th reference stroke (a right stroke in the wrong place or order
  scores nothing, though it may add to ``iou``).

Per stroke type the mean stroke IoU says where a method falls short; with a run, the oracle's
scores on the same characters stand beside the policy's as the ceiling (``ceilings``), and
``--gallery PNG`` shows the first characters as reference | each method's writing.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np
import torch

from calligraphy.config.values import make_writer_config
from calligraphy.core.images import grid_image
from calligraphy.data import STROKE_TYPES, load_records
from calligraphy.data.dataset import SPLITS, character_split
from calligraphy.writing.character import CharacterError, DataStrokes
from calligraphy.writing.errors import WriteError
from calligraphy.writing.sources import load_run
from calligraphy.writing.stroke_methods import (
    FALLBACKS,
    STROKE_METHODS,
    MethodContext,
    make_stroke_method,
    runless_writer,
)
from envs import RobotWriter, WriterConfig

__all__ = ["evaluate_characters", "gallery_png", "split_characters"]

RESOLUTIONS = (64, 128)


def split_characters(split: str = "test", n: int | None = 200, test_fraction: float = 0.2, seed: int = 0) -> list[str]:
    """The first ``n`` characters of a split (the data set's split by character), by code point."""
    if split not in SPLITS:
        raise ValueError(f"unknown split {split!r}; expected one of {SPLITS}")
    recs = load_records()
    in_test = character_split(recs, test_fraction, seed)
    keep = np.ones(len(recs), bool) if split == "all" else in_test == (split == "test")
    codes = np.unique(recs.char_codes[keep])
    return [chr(c) for c in codes[: n if n is not None else len(codes)]]


def _iou(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """(..., R, R) x2 -> (...,) IoU of binarised images; two blanks score 1."""
    a, b = a.flatten(-2) >= 0.5, b.flatten(-2) >= 0.5
    union = (a | b).sum(-1).float()
    return torch.where(union > 0, (a & b).sum(-1).float() / union.clamp_min(1), torch.ones_like(union))


def _count(by: np.ndarray) -> dict[str, int]:
    return {str(m): int((by == m).sum()) for m in sorted(set(by.tolist()))}


def _score(plan, writer: WriterConfig, strokes: DataStrokes, counts: list[int], resolutions, batch: int) -> dict:
    """Per resolution: character IoU (C,), mean stroke IoU in order (C,), stroke IoU (K,), written characters (C, R, R)."""
    actions = plan.waypoints.reshape(len(plan.waypoints), -1)
    owner = torch.from_numpy(np.repeat(np.arange(len(counts)), counts))
    out = {}
    for r in resolutions:
        robot = RobotWriter(replace(writer, resolution=int(r)))
        written = torch.cat(
            [robot.write(actions[i : i + batch]).image[:, 0].cpu() for i in range(0, len(actions), batch)]
        )
        reference = strokes.reference(int(r))
        stroke_iou = _iou(written, reference)
        char_w = torch.stack([w.amax(0) for w in written.split(counts)])  # a character's strokes are contiguous
        char_r = torch.stack([w.amax(0) for w in reference.split(counts)])
        per_char = torch.zeros(len(counts)).index_add_(0, owner, stroke_iou) / torch.tensor(counts).float()
        out[r] = {
            "iou": _iou(char_w, char_r),
            "stroke_iou": per_char,
            "strokes": stroke_iou,
            "written": char_w,
            "reference": char_r,
        }
    return out


def _overall(scores: dict) -> dict:
    return {f"{k}_{r}": round(float(v[k].mean()), 4) for r, v in scores.items() for k in ("iou", "stroke_iou")}


def _check_methods(method: str, ceilings) -> None:
    for m in (method, *ceilings):
        if m not in STROKE_METHODS:
            raise ValueError(f"unknown method {m!r}; expected one of {', '.join(STROKE_METHODS)}")
        if m != method and STROKE_METHODS[m].needs_run:
            raise ValueError(
                f"a ceiling is a method that needs no run ({', '.join(k for k, v in STROKE_METHODS.items() if not v.needs_run)}), not {m!r}"
            )


def _run_setup(method: str, run_dir, device: str, waypoints: int | None = None):
    """(test_fraction, seed, run_info, policy, writer): the run's own split and robot, or the
    defaults (no run: the data set's default split, the default writer with ``waypoints`` a stroke,
    None: write.py's ``RUNLESS_WAYPOINTS``)."""
    if run_dir is None:
        if STROKE_METHODS[method].needs_run:
            raise ValueError(f"method={method} needs a run folder")
        try:
            return 0.2, 0, None, None, runless_writer(waypoints)
        except CharacterError as e:
            raise ValueError(str(e)) from None
    if waypoints is not None:
        raise ValueError("--waypoints sets the methods without a run: the run's actor (and its ceilings) write its N")
    policy, run_info = load_run(run_dir, device)
    test_fraction, seed = float(policy.cfg.data.test_fraction), int(policy.cfg.data.seed)
    return test_fraction, seed, run_info, policy, make_writer_config(policy.cfg.robot)


def _character_strokes(chars: list[str]) -> tuple[DataStrokes, list[int]]:
    """The characters' strokes, each character's contiguous and in stroke order, and their counts."""
    recs = load_records()
    groups = []
    for c in chars:
        idx = np.nonzero(recs.char_codes == ord(c))[0]
        groups.append(idx[np.argsort(recs.stroke_index[idx], kind="stable")])
    return DataStrokes(np.concatenate(groups)), [len(g) for g in groups]


def _character_rows(chars, counts, types: np.ndarray, by: np.ndarray, main: dict, resolutions) -> list[dict]:
    owner = np.repeat(np.arange(len(chars)), counts)
    rows = []
    for k, c in enumerate(chars):
        sel = owner == k
        row = {"char": c, "code": f"U+{ord(c):04X}", "strokes": int(sel.sum()), "types": "".join(types[sel])}
        for r in resolutions:
            row[f"iou_{r}"] = round(float(main[r]["iou"][k]), 4)
            row[f"stroke_iou_{r}"] = round(float(main[r]["stroke_iou"][k]), 4)
        row["written_by"] = _count(by[sel])
        rows.append(row)
    return rows


def _per_type(types: np.ndarray, by: np.ndarray, main: dict, resolutions) -> dict:
    per_type = {}
    for t in sorted(set(types)):
        sel = torch.from_numpy(types == t)
        per_type[t] = {
            "name": STROKE_TYPES[t].name,
            "n": int(sel.sum()),
            **{f"stroke_iou_{r}": round(float(main[r]["strokes"][sel].mean()), 4) for r in resolutions},
            "written_by": _count(by[sel.numpy()]),
        }
    return per_type


def _evaluate(method, run_dir, split, n, resolutions, device, fallback, batch, ceilings=("oracle",), waypoints=None):
    _check_methods(method, ceilings)
    test_fraction, seed, run_info, policy, writer = _run_setup(method, run_dir, device, waypoints)
    chars = split_characters(split, n, test_fraction, seed)
    strokes, counts = _character_strokes(chars)
    ctx = MethodContext(writer, policy, fallback, device=str(policy.device) if policy is not None else device)
    plan = make_stroke_method(method, ctx).plan(strokes)
    scores = {method: _score(plan, writer, strokes, counts, resolutions, batch)}
    for m in ceilings:  # what the same robot reaches on the same characters without a policy
        if m != method:
            scores[m] = _score(make_stroke_method(m, ctx).plan(strokes), writer, strokes, counts, resolutions, batch)
    main = scores[method]
    types = np.array(strokes.types)
    by = np.array([str(m) for m in plan.by])
    out = {
        "method": method,
        "run": run_info,
        "split": split,
        "n": len(chars),
        "strokes": len(types),
        "written_by": _count(by),
        "overall": _overall(main),
        "ceilings": {m: _overall(v) for m, v in scores.items() if m != method},
        "per_type": _per_type(types, by, main, resolutions),
        "characters": _character_rows(chars, counts, types, by, main, resolutions),
        "frame": "char_box: the writing area is the character's box",
        "brush": {"r_min": writer.brush.r_min, "r_max": writer.brush.r_max},
        "waypoints": writer.n_waypoints,
    }
    return out, scores


def evaluate_characters(
    method: str = "oracle",
    run_dir=None,
    split: str = "test",
    n: int | None = 200,
    resolutions=RESOLUTIONS,
    device: str = "cpu",
    fallback: str = "oracle",
    batch: int = 1024,
    ceilings=("oracle",),
    waypoints: int | None = None,
) -> dict:
    """The character scores of ``method``, with those of the ``ceilings`` methods (no run: oracle, fit)
    on the same characters beside them; without a run, ``waypoints`` a stroke (None: write.py's)."""
    return _evaluate(method, run_dir, split, n, resolutions, device, fallback, batch, tuple(ceilings), waypoints)[0]


def _column(item) -> int:
    """Gallery order: the oracle, the fitter, then the method evaluated (e.g. the policy)."""
    return {"oracle": 0, "fit": 1}.get(item[0], 2)


def gallery_png(scores: dict, resolution: int, rows: int = 12) -> bytes:
    """Per character a row: reference | the oracle | each other method's writing, black on white."""
    scores = dict(sorted(scores.items(), key=_column))
    first = next(iter(scores.values()))[resolution]
    k = min(rows, len(first["reference"]))
    grid = [
        torch.stack([first["reference"][i]] + [s[resolution]["written"][i] for s in scores.values()])[:, None]
        for i in range(k)
    ]
    ok, png = cv2.imencode(".png", grid_image(grid, scale=max(1, 128 // resolution), gap=2))
    if not ok:
        raise OSError("could not encode the gallery PNG")
    return png.tobytes()


def main(argv=None) -> None:
    p = argparse.ArgumentParser(
        prog="python -m calligraphy.eval characters",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("run_dir", nargs="?", default=None, help="a run folder (method=policy); none for --method oracle")
    p.add_argument(
        "--method", default=None, help=f"one of {', '.join(STROKE_METHODS)} (default: policy with a run, else oracle)"
    )
    p.add_argument("--split", default="test", choices=SPLITS)
    p.add_argument("--n", type=int, default=200, help="the first n characters by code point (0: all)")
    p.add_argument("--fallback", default="oracle", choices=FALLBACKS, help="a stroke type the run was not trained on")
    p.add_argument("--device", default="cpu")
    p.add_argument(
        "--gallery", default=None, help="write a PNG: per character reference | each method's writing (64x64)"
    )
    p.add_argument("--gallery-rows", type=int, default=12, help="characters in the gallery")
    p.add_argument(
        "--ceilings", default="oracle", help="comma list of methods that need no run (oracle, fit) scored beside it"
    )
    p.add_argument(
        "--waypoints", type=int, default=None, help="a stroke's waypoints without a run (default: write.py's, 12)"
    )
    p.add_argument("--json", action="store_true")
    a = p.parse_args(argv)
    method = a.method or ("policy" if a.run_dir else "oracle")
    if method not in STROKE_METHODS:
        p.error(f"unknown --method {method!r}; expected one of {', '.join(STROKE_METHODS)}")
    if STROKE_METHODS[method].needs_run and a.run_dir is None:
        p.error(f"--method {method} needs a run folder")
    if a.n < 0:
        p.error("--n must be >= 0")
    try:
        ceilings = tuple(c for c in a.ceilings.split(",") if c)
        out, scores = _evaluate(
            method, a.run_dir, a.split, a.n or None, RESOLUTIONS, a.device, a.fallback, 1024, ceilings, a.waypoints
        )
        if a.gallery:
            columns = " | ".join(["reference", *(m for m, _ in sorted(scores.items(), key=_column))])
            Path(a.gallery).write_bytes(gallery_png(scores, RESOLUTIONS[0], a.gallery_rows))
            out["gallery"] = {"file": str(a.gallery), "columns": columns, "rows": min(a.gallery_rows, out["n"])}
    except (ValueError, OSError, WriteError) as e:
        raise SystemExit(f"error: {e}") from None
    if a.json:
        print(json.dumps(out, ensure_ascii=False))
        return
    o = out["overall"]
    print(
        f"{out['method']}: {out['n']} {out['split']} characters, {out['strokes']} strokes (written by {out['written_by']})"
    )
    for r in RESOLUTIONS:
        print(
            f"  {r}x{r}: character IoU {o[f'iou_{r}']:.3f}, stroke IoU in order {o[f'stroke_iou_{r}']:.3f}"
            + "".join(f" ({m}: {c[f'iou_{r}']:.3f}, {c[f'stroke_iou_{r}']:.3f})" for m, c in out["ceilings"].items())
        )
    for t, row in out["per_type"].items():
        print(f"  {t} {row['name']:<8} n={row['n']:<5} stroke IoU {row['stroke_iou_64']:.3f} (64)")
