"""RESULTS.md: the repository's results page, generated from run folders (``python report.py ...
--results RESULTS.md``), so no number in it is typed by hand.

It holds the paper's Tables 2 and 3 beside ours (the paper's values from ``paper_tables``), the
method orderings per stroke compared with the paper's, the fidelity table, start vs end per method,
links to the full report and one stroke grid copied into the repository.  Every cell is the same
mean and 95% Student-t interval over seeds as report.md (``tables.aggregate``).
"""

from __future__ import annotations

import os
import shutil
from datetime import datetime
from itertools import combinations
from pathlib import Path

from calligraphy.report.build import _classes, group_runs
from calligraphy.report.document import Bullets, Cell, Heading, Image, Para, Table, render_markdown
from calligraphy.report.figures import safe_name
from calligraphy.report.paper_tables import METHOD_LABELS, STROKE_CLASSES, TABLES
from calligraphy.report.runs import find_runs, load_run
from calligraphy.report.stats import mean_ci
from calligraphy.report.tables import METRICS, Metric, aggregate, class_names, fmt, format_cell

__all__ = ["WAYPOINT", "build_results", "compare", "ordering", "verdict"]

WAYPOINT = Metric(
    "waypoint_dist",
    "Waypoint distance to the oracle",
    "waypoint_dist",
    "lower",
    end="fidelity_end",
    start="fidelity_start",
    reference="fidelity_oracle",
    reference_label="oracle",
)
EMPTY = mean_ci([])


# -- comparisons, computed ------------------------------------------------------------------------
def overlap(a: dict, b: dict) -> bool | None:
    """Whether the two 95% intervals overlap; None when either has no interval (fewer than 2 values)."""
    if not a["n"] or not b["n"] or a["half_width"] is None or b["half_width"] is None:
        return None
    return abs(a["mean"] - b["mean"]) <= a["half_width"] + b["half_width"]


def _seeds(a: dict, b: dict) -> str:
    return f"{a['n']} seeds" if a["n"] == b["n"] else f"{a['n']} and {b['n']} seeds"


def compare(a: dict, b: dict, better: str = "lower") -> dict:
    """Is ``a`` better than ``b``?  {"better": bool | None (None: equal means or a value missing),
    "overlap": bool | None, "resolved": bool (intervals exist and do not overlap)}."""
    if not a["n"] or not b["n"]:
        return {"better": None, "overlap": None, "resolved": False}
    d = a["mean"] - b["mean"]
    better_ = None if d == 0 else (d < 0) == (better == "lower")
    ov = overlap(a, b)
    return {"better": better_, "overlap": ov, "resolved": ov is False and better_ is not None}


def verdict(start: dict, end: dict, better: str) -> str:
    """ "end better than start: ..." in words, from the two mean_ci cells."""
    if not start["n"] or not end["n"]:
        return "– (no " + ("start" if end["n"] else "end" if start["n"] else "start or end") + " value)"
    c = compare(end, start, better)
    if c["overlap"] is None:
        return f"not resolved (n={min(start['n'], end['n'])}: no interval)"
    if c["better"] is None:
        return "no (equal means)"
    if c["overlap"]:
        return f"not resolved (intervals overlap; end {'better' if c['better'] else 'worse'} in mean)"
    return "yes (intervals don't overlap)" if c["better"] else "no: worse (intervals don't overlap)"


def ordering(cells: dict[str, dict], labels: dict[str, str], better: str = "lower") -> str:
    """ "A 1.00 < B 2.00 = C 2.00", best first, from {method: mean_ci} (methods without a value left out)."""
    have = [m for m in cells if cells[m]["n"]]
    have.sort(key=lambda m: cells[m]["mean"] if better == "lower" else -cells[m]["mean"])
    out = ""
    for i, m in enumerate(have):
        if i:
            out += " = " if cells[m]["mean"] == cells[have[i - 1]]["mean"] else (" < " if better == "lower" else " > ")
        out += f"{labels[m]} {fmt(cells[m]['mean'])}"
    return out


def order_line(stroke: int, cls: str, names: dict, paper: dict[str, float], ours: dict[str, dict]) -> tuple[str, str]:
    """One stroke's bullet: the paper's ordering, ours, same/differs, and the pairs not resolved.
    Returns (text, status) with status "same", "differs" or "no data"."""
    labels = {m: METHOD_LABELS.get(m, m) for m in paper}
    head = f"**Stroke {stroke}** ({cls} {names.get(cls, '')}".rstrip() + ")"
    paper_cells = {m: {"n": 1, "mean": v} for m, v in paper.items()}
    text = f"{head} — paper: {ordering(paper_cells, labels)}"
    present = [m for m in paper if ours[m]["n"]]
    if len(present) < 2:
        return text + "; here: fewer than two of these methods have a value.", "no data"
    text += f"; here: {ordering({m: ours[m] for m in present}, labels)}"
    by_paper = sorted(present, key=paper.get)
    reversed_, unresolved = [], []
    for a, b in combinations(by_paper, 2):  # a is better than b in the paper
        c = compare(ours[a], ours[b])
        if c["better"] is not True:
            reversed_.append((a, b, c))
        if not c["resolved"]:
            unresolved.append((a, b))
    if not reversed_:
        text += " — same order as the paper."
        status = "same"
    else:
        resolved = [f"{labels[b]} before {labels[a]}" for a, b, c in reversed_ if c["resolved"]]
        text += (
            " — **differs from the paper**"
            + (f" (resolved: {'; '.join(resolved)})" if resolved else " (in unresolved pairs only)")
            + "."
        )
        status = "differs"
    if unresolved:
        text += (
            " Not resolved at "
            + "; ".join(f"{_seeds(ours[a], ours[b])}: {labels[a]} vs {labels[b]}" for a, b in unresolved)
            + " (95% intervals overlap, or fewer than 2 seeds)."
        )
    else:
        text += " Every pair resolved (95% intervals do not overlap)."
    return text, status


# -- the document -----------------------------------------------------------------------------------
def _label(m: str) -> str:
    return f"{m} ({METHOD_LABELS[m]})" if m in METHOD_LABELS else m


def _seconds(x: float | None) -> str:
    if x is None:
        return "–"
    return f"{x:.0f} s ({x / 3600:.2f} h)" if x >= 3600 else f"{x:.0f} s" if x >= 10 else f"{x:.2f} s"


def _header(command: str, machine: str | None, by_method: dict, unevaluated: list) -> list:
    runs = [r for rs in by_method.values() for r in rs]
    devices = sorted({str(r.summary["device"]) for r in runs if r.summary.get("device") is not None})
    total = [r.summary.get("total_wall_s") for r in runs]
    have_total = [t for t in total if t is not None]
    blocks = [
        Heading(1, "Results"),
        Para(
            "Generated, not written: every number here is read from the run folders (eval.json, "
            "summary.json) or, for the paper's columns, from `calligraphy/report/paper_tables.py`. "
            "To update it, rerun the command."
        ),
        Bullets(
            [
                f"Command: `{command}`",
                f"Date: {datetime.now().astimezone().strftime('%Y-%m-%d %H:%M %Z')}",
                f"Machine: {machine or 'not given (--machine)'}; device in the runs' summary.json: {', '.join(devices) or '–'}",
                f"Wall time: {_seconds(sum(have_total) if have_total else None)} in all, training and evaluation of "
                f"{len(have_total)} run{'s' * (len(have_total) != 1)} (summary.json `total_wall_s`)"
                + (f"; {len(total) - len(have_total)} runs without it" if len(have_total) < len(total) else ""),
            ]
        ),
    ]
    items = []
    for m, rs in by_method.items():
        w = mean_ci(r.summary.get("wall_s") for r in rs)
        t = mean_ci(r.summary.get("total_wall_s") for r in rs)
        items.append(
            f"{_label(m)}: {len(rs)} run{'s' * (len(rs) != 1)}, seeds {', '.join(str(r.seed) for r in rs)}; "
            f"per run: training {format_cell(w)} s, training + evaluation {format_cell(t)} s"
        )
    blocks += [
        Para(f"{len(runs)} runs, {len(by_method)} methods (per run: mean ± 95% interval over its runs):"),
        Bullets(items),
    ]
    rows = [
        [
            m,
            str(r.seed),
            str(r.summary.get("device", "–")),
            fmt(r.summary.get("wall_s")),
            fmt(r.summary.get("total_wall_s")),
        ]
        for m, rs in by_method.items()
        for r in rs
    ]
    blocks.append(
        Table(
            ["method", "seed", "device", "training s", "total s"],
            rows,
            align="lrlrr",
            caption="Per run (summary.json `wall_s`: training; `total_wall_s`: training + evaluation).",
        )
    )
    if unevaluated:
        blocks.append(Para(f"Left out: {len(unevaluated)} run folders without eval.json."))
    return blocks


def _cell(agg: dict, mid: str, role: str, m: str, c: str) -> dict:
    return agg.get(mid, {}).get(role, {}).get(m, {}).get(c, EMPTY)


def _fid_metric(agg: dict, methods: list[str]) -> str:
    """Inception FID (the paper's metric) when every method of the table that has runs has it, else
    the stroke-feature FID."""

    def has(mid, m):
        return any(_cell(agg, mid, "end", m, c)["n"] for c in STROKE_CLASSES)

    present = [m for m in methods if has("fid_stroke", m) or has("fid_inception", m)]
    if present and "fid_inception" in agg and all(has("fid_inception", m) for m in present):
        return "fid_inception"
    return "fid_stroke"


def _paper_table(name: str, spec: dict, agg: dict, by_method: dict, names: dict) -> list:
    paper = spec["values"]
    methods = list(paper)
    mid = _fid_metric(agg, methods)
    mlabel = agg.get(mid, {}).get("label", "Stroke-feature FID")
    n_runs = {m: len(by_method.get(m, [])) for m in methods}
    blocks = [Heading(2, f"{name}: FID per stroke, the paper's and ours (paper section {spec['section']})")]
    others = [
        m
        for m in methods
        if mid == "fid_stroke" and any(_cell(agg, "fid_inception", "end", m, c)["n"] for c in STROKE_CLASSES)
    ]
    note = (
        f" {', '.join(f'`{m}`' for m in others)} also {'has' if len(others) == 1 else 'have'} an Inception FID, not every method here does: see report.md."
        if others
        else ""
    )
    blocks.append(
        Para(
            f"Ours: {mlabel} of the strokes the trained actor writes against the training set, mean ± 95% "
            f"interval over seeds; lower is better; bold: the lowest of ours per row. The paper reports one "
            f"number per cell (Inception FID, no interval).{note}"
        )
    )
    header = ["paper's row", "our class"]
    for m in methods:
        lab = METHOD_LABELS.get(m, m)
        header += [
            f"{lab}: paper",
            f"{lab}: ours, {mlabel} ({n_runs[m]} seed{'s' * (n_runs[m] != 1)})"
            if n_runs[m]
            else f"{lab}: ours (no runs)",
        ]
    header.append(f"floor (real vs real), {mlabel}")
    rows = []
    for i, c in enumerate(list(STROKE_CLASSES) + ["all"]):
        ours = {m: _cell(agg, mid, "end", m, c) for m in methods}
        have = [m for m in methods if ours[m]["n"]]
        best = min((ours[m]["mean"] for m in have), default=None) if len(have) > 1 else None
        row = [f"Stroke {i + 1}" if c != "all" else "–", f"{c} {names.get(c, '')}".strip()]
        for m in methods:
            row += [
                f"{paper[m][i]:.2f}" if c != "all" else "–",
                Cell(
                    format_cell(ours[m], n_runs[m]),
                    bold=best is not None and ours[m]["n"] > 0 and ours[m]["mean"] == best,
                ),
            ]
        row.append(format_cell(agg.get(mid, {}).get("reference", {}).get(c, EMPTY)))
        rows.append(row)
    blocks.append(Table(header, rows, align="ll" + "r" * (len(header) - 2)))

    blocks.append(Heading(3, f"{name}: method ordering per stroke, the paper's vs ours ({mlabel})"))
    lines, status = [], []
    for i, c in enumerate(STROKE_CLASSES):
        text, s = order_line(
            i + 1, c, names, {m: paper[m][i] for m in methods}, {m: _cell(agg, mid, "end", m, c) for m in methods}
        )
        lines.append(text)
        status.append(s)
    blocks.append(Bullets(lines))
    same = [f"{i + 1}" for i, s in enumerate(status) if s == "same"]
    diff = [f"{i + 1}" for i, s in enumerate(status) if s == "differs"]
    blocks.append(
        Para(
            f"Same order as the paper in {len(same)} of {len(status)} strokes"
            + (f" ({', '.join(same)})" if same else "")
            + f"; differs in {len(diff)}"
            + (f" ({', '.join(diff)})" if diff else "")
            + (f"; {len(status) - len(same) - len(diff)} without data" if len(same) + len(diff) < len(status) else "")
            + "."
        )
    )
    return blocks


def _method_table(agg: dict, mid: str, by_method: dict, classes: list[str], names: dict, reference: bool) -> Table:
    e = agg[mid]
    methods = list(by_method)
    n_runs = {m: len(rs) for m, rs in by_method.items()}
    header = ["class"] + [f"{_label(m)}, {n_runs[m]} seed{'s' * (n_runs[m] != 1)}" for m in methods]
    if reference:
        header += [e["reference_label"], *e.get("extra_references", {})]
    rows = []
    for c in classes:
        row = ["all" if c == "all" else f"{c} {names.get(c, '')}".strip()]
        row += [Cell(format_cell(e["end"][m][c], n_runs[m]), bold=m in e["best"][c]) for m in methods]
        if reference:
            row.append(format_cell(e["reference"][c]))
            row += [format_cell(cells[c]) for cells in e.get("extra_references", {}).values()]
        rows.append(row)
    return Table(header, rows)


def _fidelity(agg: dict, by_method: dict, classes: list[str], names: dict) -> list:
    blocks = [Heading(2, "Fidelity: writing held-out test strokes from their images")]
    if "iou" not in agg:
        return blocks + [
            Para(
                "No run has fidelity values (eval.json `fidelity_end`: it needs a test split, `data.test_fraction` > 0)."
            )
        ]
    blocks.append(
        Para(
            "Each trained actor is shown every held-out test stroke image and writes it; IoU between the "
            "input image and the written one, per class, mean ± 95% interval over seeds; higher is better; "
            "bold: the best method per row. Oracle: the oracle's own waypoints replayed (the ceiling), "
            "averaged over all runs. The paper does not measure this."
        )
    )
    blocks.append(_method_table(agg, "iou", by_method, classes, names, reference=True))
    if WAYPOINT.id in agg:
        blocks.append(
            Para(
                'Waypoint distance to the oracle (eval.json `fidelity_end[class]["waypoint_dist"]`): mean '
                "per-waypoint Euclidean distance in (u, v, z) between the actor's waypoints and the oracle's; "
                "lower is better (the oracle's own is 0)."
            )
        )
        blocks.append(_method_table(agg, WAYPOINT.id, by_method, classes, names, reference=False))
    return blocks


START_END = (("fid_stroke", "Stroke-feature FID"), ("fid_inception", "Inception FID"), ("iou", "Fidelity IoU"))


def _start_end(agg: dict, by_method: dict) -> list:
    blocks = [
        Heading(2, "Start vs end: did training improve anything?"),
        Para(
            "Start: the untrained actor (after GAN pre-training, before the first actor-critic update); end: "
            "the trained actor; the same runs, all classes together (`all`), mean ± 95% interval over seeds. "
            '"yes" needs the end better in mean and the two intervals apart.'
        ),
    ]
    n_runs = {m: len(rs) for m, rs in by_method.items()}
    per_method = {m: [] for m in by_method}
    for mid, label in START_END:
        if mid not in agg:
            blocks.append(Para(f"{label}: computed in no run."))
            continue
        e = agg[mid]
        rows = []
        for m in by_method:
            s, t = e["start"][m]["all"], e["end"][m]["all"]
            v = verdict(s, t, e["better"])
            per_method[m].append(f"{label} {v}")
            rows.append([_label(m), format_cell(s, n_runs[m]), format_cell(t, n_runs[m]), v])
        blocks.append(
            Table(
                ["method", "start", "end", "end better than start?"],
                rows,
                align="lrrl",
                caption=f"{label} ({e['better']} is better).",
            )
        )
    blocks.append(Para("Verdict per method, end better than start:"))
    blocks.append(Bullets([f"{_label(m)}: " + "; ".join(v) for m, v in per_method.items()]))
    return blocks


def _rel(path: Path, base: Path) -> str:
    return Path(os.path.relpath(Path(path).resolve(), base.resolve())).as_posix()


def _figures(
    report: dict, by_method: dict, classes: list[str], names: dict, base: Path, figures_dir: Path
) -> tuple[list, list]:
    blocks = [Heading(2, "Full report and figures")]
    items = [
        f"[report.md]({_rel(report['markdown'], base)}) and [report.html]({_rel(report['html'], base)}) "
        "(one self-contained page): every metric (FID, KID, stroke and Inception), start tables, curves"
    ]
    items += [f"stroke grid of {m}: [{Path(p).name}]({_rel(p, base)})" for m, p in report.get("grids", {}).items()]
    blocks += [Para("In the report folder (run folders are not in the repository):"), Bullets(items)]
    copied = []
    grids = report.get("grids", {})
    pick = next((m for m in ("paper", *by_method) if m in grids), None)
    if pick is None:
        blocks.append(Para("No stroke grid: no run has a written.pt."))
        return blocks, copied
    figures_dir.mkdir(parents=True, exist_ok=True)
    dst = figures_dir / f"grid_{safe_name(pick)}.png"
    shutil.copyfile(grids[pick], dst)
    copied.append(dst)
    seed = next(r.seed for r in by_method[pick] if r.written is not None)
    rows = ", ".join(f"{c} {names.get(c, '')}".strip() for c in classes if c != "all")
    blocks.append(
        Image(
            dst,
            f"{pick} strokes",
            f"{_label(pick)}, seed {seed}. Rows: {rows}. Left: the first 8 strokes "
            "per class the trained actor wrote (written.pt); right: 8 training strokes of the class.",
        )
    )
    return blocks, copied


def build_results(
    folders,
    results_path,
    report: dict,
    command: str,
    machine: str | None = None,
    notes: str | None = None,
    figures_dir=None,
) -> dict:
    """Write the results document ``results_path`` (Markdown) over the runs under ``folders``;
    ``report`` is build_report's return (for the links and the grid).  The embedded grid is copied
    to ``figures_dir`` (default: docs/results beside ``results_path``).  Returns the paths written."""
    results_path = Path(results_path)
    base = results_path.parent
    figures_dir = Path(figures_dir) if figures_dir is not None else base / "docs" / "results"
    paths, unevaluated = find_runs([Path(f) for f in folders])
    by_method = group_runs(
        [r for r in map(load_run, paths) if r.state == "finished"]
    )  # as the report: unfinished runs left out
    runs = [r for rs in by_method.values() for r in rs]
    classes = _classes(runs)
    names = class_names(runs, classes)
    agg = aggregate(by_method, classes, METRICS + (WAYPOINT,))

    blocks = _header(command, machine, by_method, unevaluated)
    blocks.append(
        Para(
            "Stroke classes: the paper's tables number the strokes 1 to 6 without naming them (Fig. 7 "
            "labels them 1 to 6). Here Stroke i is read as the i-th class of conf/data/default.yaml, "
            f"[{', '.join(STROKE_CLASSES)}] = {', '.join(names.get(c, c) for c in STROKE_CLASSES)}: "
            "a reading, not something the paper states. The paper's numbers are a reference, not results "
            "of this code (" + "; ".join(f"{t}: section {spec['section']}" for t, spec in TABLES.items()) + ")."
        )
    )
    for name, spec in TABLES.items():
        blocks += _paper_table(name, spec, agg, by_method, names)
    blocks += _fidelity(agg, by_method, classes, names)
    blocks += _start_end(agg, by_method)
    fig_blocks, copied = _figures(report, by_method, classes, names, base, figures_dir)
    blocks += fig_blocks
    if notes is not None:
        blocks += [Heading(2, "Discussion"), Para(notes.strip("\n"))]
    base.mkdir(parents=True, exist_ok=True)
    results_path.write_text(render_markdown(blocks, base), encoding="utf-8")
    return {"results": results_path, "figures": copied, "metrics": agg}
