"""``build_report(folders, out_dir)``: runs -> tables, grids and curves -> report.md / .html / .json."""

from __future__ import annotations

import json
import os
from pathlib import Path

from calligraphy.report.document import Bullets, Heading, Image, Para, Table, render_html, render_markdown
from calligraphy.report.figures import CURVES, curve_png, grid_png, safe_name
from calligraphy.report.runs import ReportError, find_runs, load_run
from calligraphy.report.tables import aggregate, class_names, fmt, table_blocks

__all__ = ["build_report", "group_runs"]

# the paper's method (smoke: the same at the smoke budget) first, then its ablations and baselines in the paper's order; others after
ORDER = ("paper", "smoke", "ablation_nonoise", "ablation_cosine_ddpg", "baseline_chao_gan", "conditional_reward")


def group_runs(runs) -> dict[str, list]:
    by: dict[str, list] = {}
    for r in runs:
        by.setdefault(r.method, []).append(r)
    rank = {m: (ORDER.index(m) if m in ORDER else len(ORDER), i) for i, m in enumerate(by)}

    def seed_key(r):  # numeric seeds in numeric order (2 before 10); anything else after them
        return (0, r.seed, "") if isinstance(r.seed, (int, float)) else (1, 0, str(r.seed))

    return {m: sorted(by[m], key=lambda r: (seed_key(r), str(r.path))) for m in sorted(by, key=rank.get)}


def _classes(runs) -> list[str]:
    seen = []
    for r in runs:
        seen += [c for c in r.classes if c not in seen]
    return seen + ["all"]


def _short(path: Path, base: Path) -> str:
    try:
        return str(path.resolve().relative_to(base.resolve())) or "."
    except ValueError:
        return str(path)


def _header(folders, runs_by_method, unevaluated, base: Path, unfinished=()) -> list:
    runs = [r for rs in runs_by_method.values() for r in rs]
    blocks = [
        Heading(1, "Calligraphy robot: results report"),
        Para("Folders: " + ", ".join(f"`{f}`" for f in folders)),
        Para(
            f"{len(runs)} runs, {len(runs_by_method)} methods. Every number below is read from the "
            "run folders (eval.json, summary.json, logs/); the aggregated tables are also in report.json."
        ),
    ]
    items = []
    for m, rs in runs_by_method.items():
        seeds = [r.seed for r in rs]
        dup = {s for s in seeds if seeds.count(s) > 1}
        note = (
            f" — seed {', '.join(map(str, sorted(dup, key=str)))} appears more than once: those runs count as separate samples"
            if dup
            else ""
        )
        items.append(f"{m}: seeds {', '.join(map(str, seeds))} ({len(rs)} run{'s' * (len(rs) != 1)}){note}")
    blocks.append(Bullets(items))
    rows = []
    for m, rs in runs_by_method.items():
        for r in rs:
            s = r.summary
            rows.append(
                [
                    m,
                    str(r.seed),
                    str(s.get("device", "–")),
                    fmt(s.get("wall_s")),
                    fmt(s.get("total_wall_s")),
                    str(s.get("stopped_by", "–")),
                    str(s.get("gan_iterations", "–")),
                    str(s.get("ac_iterations", "–")),
                    _short(r.path, base),
                ]
            )
    blocks.append(
        Table(
            ["method", "seed", "device", "training s", "total s", "stopped by", "GAN it.", "AC it.", "folder"],
            rows,
            align="lrlrrlrrl",
            caption=f"Runs (folders relative to `{base}`; times from summary.json: training, and training + evaluation).",
        )
    )
    if unevaluated:
        blocks.append(Para(f"Left out, no eval.json: {', '.join(_short(p, base) for p in unevaluated)}."))
    if unfinished:
        blocks.append(
            Para(
                "Left out, not finished: " + ", ".join(f"{_short(r.path, base)} ({r.state})" for r in unfinished) + "."
            )
        )
    return blocks


def _load_finished(folders: list[Path]) -> tuple[list, list, list[Path]]:
    """(finished runs, unfinished runs, folders without eval.json) under ``folders``."""
    if not folders:
        raise ReportError("no folders given")
    paths, unevaluated = find_runs(folders)
    runs = [load_run(p) for p in paths]
    # killed, interrupted, failed: their numbers are not a run's
    unfinished = [r for r in runs if r.state != "finished"]
    runs = [r for r in runs if r.state == "finished"]
    if not runs:
        raise ReportError("no finished runs: " + "; ".join(f"{r.path} ({r.state})" for r in unfinished))
    return runs, unfinished, unevaluated


def _grid_blocks(by_method: dict, classes: list[str], names: dict, out: Path) -> tuple[list, dict]:
    """One written-vs-training grid per method (its first run with a written.pt), and their paths."""
    blocks, grids, notes = [Heading(2, "What the robot writes (the paper's Figs. 11 and 12)")], {}, []
    rows = ", ".join(f"{c} {names.get(c, '')}".strip() for c in classes if c != "all")
    for m, rs in by_method.items():
        run = next((r for r in rs if r.written is not None), None)
        if run is None:
            notes.append(f"{m}: no written.pt in any run")
            continue
        try:
            path, note = grid_png(run, out / f"grid_{safe_name(m)}.png", [c for c in classes if c != "all"])
        except (KeyError, OSError, RuntimeError, ValueError) as e:  # a written.pt of another layout: say so, go on
            notes.append(f"{m}: {run.path / 'written.pt'} unreadable ({type(e).__name__}: {e})")
            continue
        grids[m] = path
        blocks.append(Heading(3, m))
        blocks.append(
            Image(
                path,
                f"{m} strokes",
                f"Rows: {rows}. Left: the first 8 strokes per class the trained "
                f"actor of seed {run.seed} wrote (written.pt); right: 8 training strokes of the class."
                + (f" ({note})" if note else ""),
            )
        )
    if notes:
        blocks.append(Para("No grid: " + "; ".join(notes) + "."))
    return blocks, grids


def _curve_blocks(by_method: dict, runs: list, out: Path, base: Path) -> tuple[list, dict]:
    """One PNG per logged training curve (CURVES), every method on it, and their paths."""
    blocks, curves = [Heading(2, "Training curves")], {}
    for name in CURVES:
        path = curve_png(by_method, name, out / f"curve_{safe_name(name)}.png")
        if path is None:
            blocks.append(Para(f"`{name}`: logged by no run."))
            continue
        curves[name] = path
        blocks.append(Image(path, name))
    no_csv = [_short(r.path, base) for r in runs if r.scalars_dir is None]
    if no_csv:
        blocks.append(
            Para(
                "No CSV scalars (logger other than csv, or none) in: "
                + ", ".join(no_csv)
                + "; their curves are left out."
            )
        )
    return blocks, curves


RUN_FIELDS = ("device", "wall_s", "total_wall_s", "stopped_by", "gan_iterations", "ac_iterations")


def _report_data(folders, by_method: dict, classes: list[str], names: dict, agg: dict) -> dict:
    """report.json: the runs (summary fields), methods, classes and the aggregated metrics."""
    return {
        "folders": [str(f) for f in folders],
        "runs": [
            {"path": str(r.path), "method": r.method, "seed": r.seed, **{k: r.summary.get(k) for k in RUN_FIELDS}}
            for rs in by_method.values()
            for r in rs
        ],
        "methods": {m: {"seeds": [r.seed for r in rs], "n_runs": len(rs)} for m, rs in by_method.items()},
        "classes": {c: names.get(c, "") for c in classes},
        "interval": "95% Student t: t.ppf(0.975, n-1) * std(ddof=1) / sqrt(n)",
        "metrics": agg,
    }


def build_report(folders, out_dir=None) -> dict:
    """Write report.md, report.html (self-contained), report.json and the PNGs to ``out_dir``
    (default ``<first folder>/report``); return their paths."""
    folders = [Path(f) for f in ([folders] if isinstance(folders, (str, os.PathLike)) else folders)]
    runs, unfinished, unevaluated = _load_finished(folders)
    out = Path(out_dir) if out_dir is not None else folders[0] / "report"
    out.mkdir(parents=True, exist_ok=True)
    base = Path(os.path.commonpath([str(f.resolve()) for f in folders]))
    by_method = group_runs(runs)
    classes = _classes(runs)
    names = class_names(runs, classes)
    agg = aggregate(by_method, classes)

    blocks = _header(folders, by_method, unevaluated, base, unfinished)
    blocks += [Heading(2, "Metrics per stroke class (the paper's Tables 2 and 3)")]
    blocks += table_blocks(agg, by_method, classes, names)
    grid_blocks, grids = _grid_blocks(by_method, classes, names, out)
    curve_blocks, curves = _curve_blocks(by_method, runs, out, base)
    blocks += grid_blocks + curve_blocks

    md, html_path, json_path = out / "report.md", out / "report.html", out / "report.json"
    md.write_text(render_markdown(blocks, out), encoding="utf-8")
    html_path.write_text(render_html(blocks, "Calligraphy robot report"), encoding="utf-8")
    data = _report_data(folders, by_method, classes, names, agg)
    json_path.write_text(json.dumps(data, indent=1, ensure_ascii=False), encoding="utf-8")
    return {
        "out_dir": out,
        "markdown": md,
        "html": html_path,
        "json": json_path,
        "grids": grids,
        "curves": curves,
        "runs": [r.path for r in runs],
        "unfinished": [(r.path, r.state) for r in unfinished],
    }
