"""``python -m calligraphy.bench character FOLDER [--method refine] [--limit 20] --json``: the time to write one
character image, as a user's write does it: each image of FOLDER (named by its character, as
``python -m calligraphy.eval images`` reads them) cut, planned by the method on its own (not batched with
the others) and written at 128 px, in one process after one warm-up; the mean and median seconds and the
character IoU of those writes.  The process's own start (torch, Warp) is not in it."""

from __future__ import annotations

import json
import time
from dataclasses import replace

import numpy as np

from calligraphy.core.machine import describe
from calligraphy.eval.images import RESOLUTION, character_images, cut_image, plan_together, score, written_strokes
from calligraphy.writing.stroke_methods import MethodContext, make_stroke_method, runless_writer


def write_one(path, planner, writer) -> tuple[float, float]:
    """(seconds, character IoU) of one image: cut, planned alone, written and scored."""
    start = time.perf_counter()
    cut, _ = cut_image(path)
    (waypoints,) = plan_together([cut], planner)
    row = score(cut, written_strokes(waypoints, writer), writer)
    return time.perf_counter() - start, row["iou"]


def bench_character(args) -> None:
    files = character_images(args.folder)[: args.limit]
    writer = replace(runless_writer(), resolution=RESOLUTION, on_unreachable="clamp")
    planner = make_stroke_method(args.method, MethodContext(writer, None, "oracle", device=args.device))
    write_one(files[0], planner, writer)  # warm-up: Warp's kernels loaded, the data's records read
    seconds, ious = zip(*(write_one(p, planner, writer) for p in files))
    out = {
        "bench": "character",
        "folder": str(args.folder),
        "method": args.method,
        "characters": len(files),
        "device": args.device,
        "machine": describe(args.device),
        "mean_s": round(float(np.mean(seconds)), 3),
        "median_s": round(float(np.median(seconds)), 3),
        "iou": round(float(np.mean(ious)), 4),
    }
    print(
        json.dumps(out, ensure_ascii=False)
        if args.json
        else f"{out['method']}: {out['mean_s']} s a character (median {out['median_s']}), IoU {out['iou']}, {out['characters']} characters"
    )
