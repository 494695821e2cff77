"""The fidelity of a writer (a shipped one, a save_pretrained folder or a run folder): its actor
writing the held-out test strokes of the data it was trained on, or a fixed subset of them.

``python -m calligraphy.eval writer best_all_types [--per-class 30] --json``.  The subset is the first
``per_class`` test strokes of each class in the split's order, so the same strokes every time: the
shipped writers' cards record that figure, and a test re-measures it.
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from calligraphy.config.values import make_writer_config
from calligraphy.core.run_files import RunFolderError
from calligraphy.data import StrokeDataset
from calligraphy.data.from_config import make_dataset
from calligraphy.eval.fidelity import fidelity
from calligraphy.nets.policy import Policy
from calligraphy.nets.writers import load_policy


def test_strokes(policy: Policy, per_class: int | None = None):
    """The writer's held-out test split (its own data settings), or its first ``per_class`` strokes of each class."""
    cfg = policy.cfg
    if cfg.data.get("folder"):
        raise RunFolderError("this writer trained on a folder of images, which holds no test split")
    ds = make_dataset(cfg.data, "test")
    if per_class is None:
        return ds
    labels = ds.labels.numpy()
    keep = np.concatenate([np.nonzero(labels == k)[0][:per_class] for k in range(len(ds.classes))])
    d = cfg.data
    return StrokeDataset(
        classes=ds.classes,
        resolution=d.resolution,
        normalisation=d.normalisation,
        margin=d.margin,
        record_indices=ds.record_indices[np.sort(keep)],
    )


def writer_fidelity(policy: Policy, per_class: int | None = None) -> dict:
    """Per class and "all": ``n``, ``iou`` and the waypoint distances (calligraphy/eval/fidelity.py)."""
    ds = test_strokes(policy, per_class)
    return fidelity(policy, ds, make_writer_config(policy.cfg.robot), str(policy.device))


def main(argv) -> int:
    p = argparse.ArgumentParser(prog="python -m calligraphy.eval writer", description=__doc__)
    p.add_argument("writer", help="a shipped writer's name, a save_pretrained folder or a run folder")
    p.add_argument("--per-class", type=int, default=None, help="the first N test strokes of each class (default all)")
    p.add_argument("--device", default="cpu")
    p.add_argument("--json", action="store_true")
    a = p.parse_args(argv)
    if a.per_class is not None and a.per_class < 1:
        p.error(f"--per-class must be a positive integer, got {a.per_class}")
    try:
        rows = writer_fidelity(load_policy(a.writer, a.device), a.per_class)
    except RunFolderError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    out = {"writer": a.writer, "per_class": a.per_class, "fidelity": rows, "fidelity_iou": rows["all"]["iou"]}
    print(
        json.dumps(out, ensure_ascii=False)
        if a.json
        else "\n".join(f"{k} IoU {v['iou']:.4f} (n={v['n']})" for k, v in rows.items())
    )
    return 0
