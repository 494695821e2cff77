"""The report's PNGs: written-vs-real stroke grids (the paper's Figs. 11 and 12) and training curves."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import torch
from matplotlib.figure import Figure
from omegaconf import OmegaConf
from PIL import Image, ImageDraw, ImageFont

from calligraphy.core.safe_load import load_tensors
from calligraphy.data.from_config import make_dataset
from calligraphy.report.runs import Run, read_scalars

__all__ = ["CURVES", "curve_png", "grid_png", "real_strokes", "safe_name"]

CURVES = ("train/reward", "train/loss_critic", "train/loss_actor", "train/loss_discriminator")
PER_ROW = 8
SCALE = 3
GAP = 3
BLOCK_GAP = 24


def safe_name(s: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", s)


def _font(size: int):
    try:
        return ImageFont.load_default(size=size)  # Pillow >= 10.1: a scalable font
    except TypeError:
        return ImageFont.load_default()


_real_cache: dict[str, object] = {}


def real_strokes(run: Run):
    """The run's training set (``make_dataset(cfg.data, "train")``), built once per data config."""
    key = json.dumps(run.config.get("data"), sort_keys=True)
    if key not in _real_cache:
        _real_cache[key] = make_dataset(OmegaConf.create(run.config["data"]), "train")
    return _real_cache[key]


def _tile(images: torch.Tensor, h: int, w: int) -> np.ndarray:
    """(K, 1, h, w) with ink = 1 -> one uint8 row, black ink on white, grey gaps, PER_ROW slots."""
    row = np.full((h, PER_ROW * (w + GAP) - GAP), 200, np.uint8)
    for j, img in enumerate(images[:PER_ROW]):
        ink = img[0].float().clamp(0, 1).cpu().numpy()
        row[:, j * (w + GAP) : j * (w + GAP) + w] = (255 * (1 - ink)).astype(np.uint8)
    return row


def grid_png(run: Run, path: Path, classes: list[str]) -> tuple[Path, str | None]:
    """Rows = classes; left the first 8 strokes the trained actor wrote (written.pt, "end"), right 8
    training strokes of the class.  Returns (path, a note when the real strokes could not be loaded)."""
    written = load_tensors(run.written, what="written strokes")["end"]
    run_classes = run.classes
    note, real = None, None
    try:
        real = real_strokes(run)
    except Exception as e:  # e.g. a data.folder of another machine: the written half still shows
        note = f"training strokes not shown ({type(e).__name__}: {e})"
    h, w = written["images"].shape[-2:]
    label_w, head_h = 28, 18
    block_w = PER_ROW * (w + GAP) - GAP
    width = label_w + block_w + (BLOCK_GAP + block_w if real is not None else 0)
    canvas = np.full((len(classes) * (h + GAP), width), 255, np.uint8)
    for i, c in enumerate(classes):
        y = i * (h + GAP)
        if c in run_classes:
            k = run_classes.index(c)
            canvas[y : y + h, label_w : label_w + block_w] = _tile(written["images"][written["labels"] == k], h, w)
            if real is not None and c in list(real.classes):
                kr = list(real.classes).index(c)
                canvas[y : y + h, label_w + block_w + BLOCK_GAP :] = _tile(real.images[real.labels == kr], h, w)
    img = Image.fromarray(canvas).resize((width * SCALE, canvas.shape[0] * SCALE), Image.NEAREST)
    out = Image.new("L", (img.width, img.height + head_h * SCALE // 2 + 8), 255)
    out.paste(img, (0, out.height - img.height))
    draw, font = ImageDraw.Draw(out), _font(18)
    top = out.height - img.height
    draw.text((label_w * SCALE, 4), f"written by the trained actor (seed {run.seed})", fill=0, font=font)
    if real is not None:
        draw.text(((label_w + block_w + BLOCK_GAP) * SCALE, 4), "training strokes", fill=0, font=font)
    for i, c in enumerate(classes):  # class codes: the default font has no CJK glyphs; the caption names them
        draw.text((6, top + (i * (h + GAP) + h // 2) * SCALE - 10), c, fill=0, font=_font(22))
    path.parent.mkdir(parents=True, exist_ok=True)
    out.save(path)
    return path, note


def _method_curve(runs: list[Run], name: str):
    """(steps, mean, min, max) over the runs that logged ``name``, on the union of their steps."""
    series = [s for s in (read_scalars(r, name) for r in runs) if s]
    if not series:
        return None
    steps = sorted(set().union(*series))
    vals = [[s[t] for s in series if t in s] for t in steps]
    return (
        np.array(steps),
        np.array([np.mean(v) for v in vals]),
        np.array([min(v) for v in vals]),
        np.array([max(v) for v in vals]),
        len(series),
    )


def curve_png(runs_by_method: dict[str, list[Run]], name: str, path: Path) -> Path | None:
    """One line per method (mean over seeds), shaded min-max; None when no run logged ``name``."""
    curves = {m: _method_curve(rs, name) for m, rs in runs_by_method.items()}
    curves = {m: c for m, c in curves.items() if c is not None}
    if not curves:
        return None
    # a Figure of its own, not pyplot's: no backend is chosen for the process and no window opens
    fig = Figure(figsize=(8, 3.6), dpi=100)
    ax = fig.subplots()
    for m, (x, mean, lo, hi, n) in curves.items():
        (line,) = ax.plot(x, mean, lw=1.4, label=f"{m} (mean of {n})" if n > 1 else m)
        if n > 1:
            ax.fill_between(x, lo, hi, color=line.get_color(), alpha=0.2, lw=0)
    # the actor-critic phase starts after GAN pre-training; mark it when all runs agree on where
    starts = {r.summary.get("gan_iterations") for rs in runs_by_method.values() for r in rs}
    if len(starts) == 1 and None not in starts:
        ax.axvline(next(iter(starts)), color="grey", ls="--", lw=0.8, label="actor-critic starts")
    ax.set_xlabel("iteration (GAN pre-training, then actor-critic)")
    ax.set_ylabel(name.split("/")[-1])
    ax.set_title(name + (" — band: min–max over seeds" if any(c[4] > 1 for c in curves.values()) else ""))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    return path
