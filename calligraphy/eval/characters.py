"""Character evaluation: write whole characters stroke by stroke and compare with the reference glyph.

``python -m calligraphy.eval characters RUN --split test --n 200 --json`` (or ``--method oracle``
with no run): the first ``n`` characters of the split in code-point order, each stroke planned by
the stroke method (``calligraphy.stroke_methods``), written by the robot in the character box and
overlaid; per character and overall, at each resolution:

* ``iou``: the written character (union of its written strokes) against the reference glyph (the
  union of its strokes' outlines, each rasterised as the data set rasterises a stroke);
* ``stroke_iou``: the stroke-order-aware score, the mean over strokes of the IoU of the k-th
  written stroke against the k-th reference stroke (a right stroke in the wrong place or order
  scores nothing, though it may add to ``iou``).

Per stroke type the mean stroke IoU says where a method falls short.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace

import numpy as np
import torch

from envs import RobotWriter, WriterConfig

from ..character import DataStrokes
from ..data import STROKE_TYPES, load_records
from ..data.dataset import SPLITS, character_split
from ..stroke_methods import FALLBACKS, STROKE_METHODS, MethodContext, make_stroke_method

__all__ = ["evaluate_characters", "split_characters"]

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


def evaluate_characters(method: str = "oracle", run_dir=None, split: str = "test", n: int | None = 200,
                        resolutions=RESOLUTIONS, device: str = "cpu", fallback: str = "oracle", batch: int = 1024) -> dict:
    if method not in STROKE_METHODS:
        raise ValueError(f"unknown method {method!r}; expected one of {', '.join(STROKE_METHODS)}")
    test_fraction, seed, run_info, trainer = 0.2, 0, None, None
    writer = WriterConfig()
    if run_dir is not None:
        from ..factory import make_writer_config
        from ..write import load_run

        trainer, run_path = load_run(run_dir, device)
        writer = make_writer_config(trainer.cfg.robot)
        test_fraction, seed = float(trainer.cfg.data.test_fraction), int(trainer.cfg.data.seed)  # the run's own split
        run_info = {"run_dir": str(run_path.resolve()), "fingerprint": trainer.fingerprint, "classes": list(trainer.train_ds.classes)}
    elif STROKE_METHODS[method].needs_run:
        raise ValueError(f"method={method} needs a run folder")
    chars = split_characters(split, n, test_fraction, seed)
    recs = load_records()
    groups = []
    for c in chars:
        idx = np.nonzero(recs.char_codes == ord(c))[0]
        groups.append(idx[np.argsort(recs.stroke_index[idx], kind="stable")])
    strokes = DataStrokes(np.concatenate(groups))
    plan = make_stroke_method(method, MethodContext(writer, trainer, fallback)).plan(strokes)
    actions = plan.waypoints.reshape(len(plan.waypoints), -1)
    owner = torch.from_numpy(np.repeat(np.arange(len(chars)), [len(g) for g in groups]))
    per_res = {}
    for r in resolutions:
        robot = RobotWriter(replace(writer, resolution=int(r)))
        written = torch.cat([robot.write(actions[i : i + batch]).image[:, 0].cpu() for i in range(0, len(actions), batch)])
        reference = strokes.reference(int(r))
        stroke_iou = _iou(written, reference)
        counts = [len(g) for g in groups]  # a character's strokes are contiguous
        char_w = torch.stack([w.amax(0) for w in written.split(counts)])
        char_r = torch.stack([w.amax(0) for w in reference.split(counts)])
        per_res[r] = (_iou(char_w, char_r), torch.zeros(len(chars)).index_add_(0, owner, stroke_iou) / torch.bincount(owner).float(), stroke_iou)
    types = np.array(strokes.types)
    by = np.array([str(m) for m in plan.by])
    rows = []
    for k, c in enumerate(chars):
        sel = (owner == k).numpy()
        row = {"char": c, "code": f"U+{ord(c):04X}", "strokes": int(sel.sum()), "types": "".join(types[sel])}
        for r in resolutions:
            row[f"iou_{r}"] = round(float(per_res[r][0][k]), 4)
            row[f"stroke_iou_{r}"] = round(float(per_res[r][1][k]), 4)
        row["written_by"] = _count(by[sel])
        rows.append(row)
    overall = {}
    for r in resolutions:
        overall[f"iou_{r}"] = round(float(per_res[r][0].mean()), 4)
        overall[f"stroke_iou_{r}"] = round(float(per_res[r][1].mean()), 4)
    per_type = {}
    for t in sorted(set(types)):
        sel = types == t
        per_type[t] = {"name": STROKE_TYPES[t].name, "n": int(sel.sum()),
                       **{f"stroke_iou_{r}": round(float(per_res[r][2][torch.from_numpy(sel)].mean()), 4) for r in resolutions},
                       "written_by": _count(by[sel])}
    return {
        "method": method,
        "run": run_info,
        "split": split,
        "n": len(chars),
        "strokes": len(types),
        "written_by": _count(by),
        "overall": overall,
        "per_type": per_type,
        "characters": rows,
        "frame": "char_box: the writing area is the character's box",
        "brush": {"r_min": writer.brush.r_min, "r_max": writer.brush.r_max},
    }


def main(argv=None) -> None:
    p = argparse.ArgumentParser(prog="python -m calligraphy.eval characters", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run_dir", nargs="?", default=None, help="a run folder (method=policy); none for --method oracle")
    p.add_argument("--method", default=None, help=f"one of {', '.join(STROKE_METHODS)} (default: policy with a run, else oracle)")
    p.add_argument("--split", default="test", choices=SPLITS)
    p.add_argument("--n", type=int, default=200, help="the first n characters by code point (0: all)")
    p.add_argument("--fallback", default="oracle", choices=FALLBACKS, help="a stroke type the run was not trained on")
    p.add_argument("--device", default="cpu")
    p.add_argument("--json", action="store_true")
    a = p.parse_args(argv)
    method = a.method or ("policy" if a.run_dir else "oracle")
    if method not in STROKE_METHODS:
        p.error(f"unknown --method {method!r}; expected one of {', '.join(STROKE_METHODS)}")
    if STROKE_METHODS[method].needs_run and a.run_dir is None:
        p.error(f"--method {method} needs a run folder")
    if a.n < 0:
        p.error("--n must be >= 0")
    from ..write import WriteError

    try:
        out = evaluate_characters(method, a.run_dir, a.split, a.n or None, device=a.device, fallback=a.fallback)
    except (ValueError, WriteError) as e:
        raise SystemExit(f"error: {e}") from None
    if a.json:
        print(json.dumps(out, ensure_ascii=False))
        return
    o = out["overall"]
    print(f"{out['method']}: {out['n']} {out['split']} characters, {out['strokes']} strokes (written by {out['written_by']})")
    for r in RESOLUTIONS:
        print(f"  {r}x{r}: character IoU {o[f'iou_{r}']:.3f}, stroke IoU in order {o[f'stroke_iou_{r}']:.3f}")
    for t, row in out["per_type"].items():
        print(f"  {t} {row['name']:<8} n={row['n']:<5} stroke IoU {row['stroke_iou_64']:.3f} (64)")
