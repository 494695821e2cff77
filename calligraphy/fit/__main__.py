"""``python -m calligraphy.fit``: waypoints for stroke images by gradient descent through the writer.

    python -m calligraphy.fit --split test --json        # the held-out test strokes: IoU per class
    python -m calligraphy.fit --folder my_scans/ --json  # a folder of class sub-folders
    python -m calligraphy.fit --image stroke.png         # one image: waypoints.json, joints.csv, preview.png, writing.gif

The images alone are used (no medians).  ``--image`` writes what ``write.py method=fit`` writes.
Any input it cannot use: ``error: ...`` on stderr, exit code 1, nothing written.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import asdict, fields
from pathlib import Path

import torch

from calligraphy.config.values import make_device
from calligraphy.core.checkpoint import save_atomic
from calligraphy.core.machine import describe
from calligraphy.data import StrokeDataset, load_image_folder
from calligraphy.fit.optimise import FitConfig, fit_strokes
from calligraphy.writing.errors import WriteError
from calligraphy.writing.stroke import write_stroke


def _config(args) -> FitConfig:
    given = {f.name: getattr(args, f.name) for f in fields(FitConfig) if getattr(args, f.name, None) is not None}
    return FitConfig(**given)


def _per_class(classes, names, labels: torch.Tensor, scores: torch.Tensor) -> dict:
    rows = {}
    for k, (letter, name) in enumerate(zip(classes, names)):
        s = scores[labels == k]
        rows[letter] = {
            "name": name,
            "n": int(len(s)),
            "iou": round(float(s.mean()), 4) if len(s) else None,
            "min_iou": round(float(s.min()), 4) if len(s) else None,
        }
    rows["all"] = {
        "n": int(len(scores)),
        "iou": round(float(scores.mean()), 4),
        "min_iou": round(float(scores.min()), 4),
    }
    return rows


def _strokes(args):
    """(images, labels, classes, class names, what) of --split or --folder."""
    if args.folder is not None:
        ds = load_image_folder(args.folder)
        return ds.images, ds.labels, ds.classes, ds.class_names, {"folder": str(Path(args.folder).resolve())}
    kwargs = {} if args.classes is None else {"classes": args.classes.split(",")}
    ds = StrokeDataset(split=args.split, **kwargs)
    images, labels = ds.images, ds.labels
    if args.limit is not None:
        keep = torch.cat([torch.nonzero(labels == k).flatten()[: args.limit] for k in range(len(ds.classes))])
        images, labels = images[keep], labels[keep]
    if len(images) == 0:
        raise ValueError(f"the {args.split} split of classes {list(ds.classes)} holds no strokes")
    return images, labels, ds.classes, ds.class_names, {"split": args.split, "limit_per_class": args.limit}


def fit_many(args) -> dict:
    device = make_device(args.device)
    images, labels, classes, names, what = _strokes(args)
    cfg = _config(args)
    start = time.perf_counter()
    result = fit_strokes(images, config=cfg, device=device)
    if device.type == "cuda":
        torch.cuda.synchronize(device)
    seconds = time.perf_counter() - start
    out = {
        **what,
        "strokes": int(len(images)),
        "fit": _per_class(classes, names, labels, result.iou),
        "start": _per_class(classes, names, labels, result.start_iou),
        "seconds": round(seconds, 2),
        "device": str(device),
        "machine": describe(device),
        "config": asdict(cfg),
    }
    if args.save is not None:
        save_atomic(
            {
                "actions": result.actions,
                "iou": result.iou,
                "start_iou": result.start_iou,
                "labels": labels,
                "classes": list(classes),
            },
            Path(args.save),
        )
        out["saved"] = str(args.save)
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m calligraphy.fit", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    what = parser.add_mutually_exclusive_group(required=True)
    what.add_argument("--split", choices=("train", "test", "all"), help="the built-in data set's split")
    what.add_argument("--folder", help="a folder of class sub-folders of stroke images")
    what.add_argument("--image", help="one stroke image: write waypoints.json, joints.csv, preview.png, writing.gif")
    parser.add_argument(
        "--classes", default=None, help="comma list of classes (--split; default: the six default classes)"
    )
    parser.add_argument("--limit", type=int, default=None, help="--split: only the first N strokes of each class")
    parser.add_argument("--stroke", default=None, help="--image: its class, recorded in waypoints.json")
    parser.add_argument("--out", default=None, help="--image: the out folder (default <image folder>/<stem>_write/)")
    parser.add_argument("--save", default=None, help="--split/--folder: save the fitted actions to this .pt file")
    parser.add_argument("--device", default="auto")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    for f in fields(FitConfig):
        if f.type in ("int", "float", int, float):
            parser.add_argument(
                f"--{f.name.replace('_', '-')}",
                dest=f.name,
                type=int if f.type in ("int", int) else float,
                default=None,
                help=f"fit setting (default {f.default})",
            )
    args = parser.parse_args(argv)
    try:
        if args.image is not None:
            try:
                out = write_stroke(
                    None,
                    args.image,
                    stroke=args.stroke,
                    out_dir=args.out,
                    device=args.device,
                    method="fit",
                    fit_config=_config(args),
                )
            except WriteError as e:
                raise ValueError(str(e)) from None
        else:
            if args.limit is not None and args.limit < 1:
                raise ValueError(f"--limit must be >= 1, got {args.limit}")
            out = fit_many(args)
    except (ValueError, OSError, RuntimeError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    if args.json or args.image is not None:
        print(json.dumps(out, indent=1, ensure_ascii=False))
    else:
        for letter, row in out["fit"].items():
            print(
                f"{letter:>4}  n={row['n']:4d}  IoU {row['iou']:.4f} (start {out['start'][letter]['iou']:.4f}, min {row['min_iou']:.4f})"
            )
        print(f"{out['strokes']} strokes in {out['seconds']} s on {out['machine']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
