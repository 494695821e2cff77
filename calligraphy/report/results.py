"""RESULTS.md: the repository's results page, generated whole, so no number in it is typed by hand.

Its inputs are all committed: the report folder's report.json (runs, metrics), the page's own data
``docs/results/results.json`` (the command, date and machine, the metrics report.json does not
hold, the grids and the figure), the report folders and CSVs the notes' placeholders name, and the
notes (``docs/results_notes/<place>.md``, inserted at the named places).  ``build_results`` writes
results.json from run folders and then the page; ``rebuild_results`` writes the page from the
committed inputs alone (``python report.py --results RESULTS.md``), and ``render_results`` is the
one function both go through.
"""

from __future__ import annotations

import json
import os
import shutil
from datetime import datetime
from pathlib import Path

from calligraphy.report.build import _classes, group_runs
from calligraphy.report.document import Bullets, Heading, Image, Para, render_markdown
from calligraphy.report.figures import safe_name
from calligraphy.report.notes import note_blocks, read_notes
from calligraphy.report.paper_tables import TABLES
from calligraphy.report.results_page import (
    WAYPOINT,
    Page,
    fidelity_blocks,
    header_blocks,
    label,
    paper_table_blocks,
    start_end_blocks,
)
from calligraphy.report.runs import ReportError, find_runs, load_run
from calligraphy.report.tables import aggregate

__all__ = ["DATA_NAME", "build_results", "rebuild_results", "render_results"]

DATA_NAME = "results.json"  # in the figures folder (default docs/results beside the page)
BEFORE_FIGURES = ("learners", "all_types", "writers")  # notes places after the start-vs-end tables
AFTER_FIGURES = ("discussion",)


def _rel(path, base: Path) -> str:
    return Path(os.path.relpath(Path(path).resolve(), Path(base).resolve())).as_posix()


def _page(report: dict, own_metrics: dict) -> Page:
    by_method = {m: [] for m in report["methods"]}
    for r in report["runs"]:
        by_method[r["method"]].append(r)
    return Page(by_method, list(report["classes"]), dict(report["classes"]), {**report["metrics"], **own_metrics})


def _figure_blocks(data: dict, page: Page, base: Path) -> list:
    report_json = Path(data["report"])
    items = [
        f"[report.md]({report_json.with_name('report.md').as_posix()}) and "
        f"[report.html]({report_json.with_name('report.html').as_posix()}) "
        "(one self-contained page): every metric (FID, KID, stroke and Inception), start tables, curves"
    ]
    items += [f"stroke grid of {m}: [{Path(p).name}]({p})" for m, p in data["grids"].items()]
    blocks = [
        Heading(2, "Full report and figures"),
        Para("In the report folder (run folders are not in the repository):"),
        Bullets(items),
    ]
    fig = data.get("figure")
    if fig is None:
        return blocks + [Para("No stroke grid: no run has a written.pt.")]
    rows = ", ".join(page.class_label(c) for c in page.classes if c != "all")
    caption = (
        f"{label(fig['method'])}, seed {fig['seed']}. Rows: {rows}. Left: the first 8 strokes per class the "
        "trained actor wrote (written.pt); right: 8 training strokes of the class."
    )
    return blocks + [Image(base / fig["path"], f"{fig['method']} strokes", caption)]


def render_results(data: dict, base, notes: dict[str, str]) -> str:
    """The page's Markdown from its data (results.json's content), the report.json it names and the
    notes (place -> text); every path is relative to ``base``, the page's folder."""
    base = Path(base)
    try:
        report = json.loads((base / data["report"]).read_text(encoding="utf-8"))
    except (OSError, ValueError) as e:
        raise ReportError(f"results: cannot read the report {base / data['report']}: {e}") from None
    page = _page(report, data["metrics"])
    blocks = header_blocks(data, page)
    for name, spec in TABLES.items():
        blocks += paper_table_blocks(name, spec, page)
    blocks += fidelity_blocks(page) + start_end_blocks(page)
    for place in BEFORE_FIGURES:
        blocks += note_blocks(notes.get(place, ""), base)
    blocks += _figure_blocks(data, page, base)
    for place in AFTER_FIGURES:
        blocks += note_blocks(notes.get(place, ""), base)
    return render_markdown(blocks, base)


def _copy_figure(report: dict, by_method: dict, base: Path, figures_dir: Path) -> dict | None:
    """The paper's stroke grid (else the first method's) copied into the repository's figures."""
    grids = report.get("grids", {})
    pick = next((m for m in ("paper", *by_method) if m in grids), None)
    if pick is None:
        return None
    figures_dir.mkdir(parents=True, exist_ok=True)
    dst = figures_dir / f"grid_{safe_name(pick)}.png"
    shutil.copyfile(grids[pick], dst)
    seed = next(r.seed for r in by_method[pick] if r.written is not None)
    return {"method": pick, "seed": seed, "path": _rel(dst, base)}


def _figures_dir(results_path: Path, figures_dir) -> Path:
    return Path(figures_dir) if figures_dir is not None else results_path.parent / "docs" / "results"


def build_results(
    folders, results_path, report: dict, command: str, machine=None, notes=None, notes_dir=None, figures_dir=None
) -> dict:
    """Write the page's data (``figures_dir``/results.json, default docs/results beside
    ``results_path``) from the runs under ``folders``, then the page.  ``report`` is build_report's
    return over the same folders (its report.json, links and grids); ``notes``: read_notes()'s,
    from ``notes_dir``.  Returns the paths written."""
    results_path = Path(results_path)
    base, figures_dir = results_path.parent, _figures_dir(results_path, figures_dir)
    paths, unevaluated = find_runs([Path(f) for f in folders])
    # as the report: unfinished runs left out
    by_method = group_runs([r for r in map(load_run, paths) if r.state == "finished"])
    classes = _classes([r for rs in by_method.values() for r in rs])
    figure = _copy_figure(report, by_method, base, figures_dir)
    data = {
        "report": _rel(report["json"], base),
        "command": command,
        "date": datetime.now().astimezone().strftime("%Y-%m-%d %H:%M %Z"),
        "machine": machine,
        "unevaluated": len(unevaluated),
        "notes": _rel(notes_dir, base) if notes_dir is not None else None,
        "grids": {m: _rel(p, base) for m, p in report.get("grids", {}).items()},
        "figure": figure,
        "metrics": aggregate(by_method, classes, (WAYPOINT,)),  # those report.json does not hold
    }
    data_path = figures_dir / DATA_NAME
    data_path.write_text(json.dumps(data, indent=1, ensure_ascii=False) + "\n", encoding="utf-8")
    base.mkdir(parents=True, exist_ok=True)
    results_path.write_text(render_results(data, base, notes or {}), encoding="utf-8")
    return {"results": results_path, "data": data_path, "figures": [base / figure["path"]] if figure else []}


def rebuild_results(results_path, notes_dir=None, figures_dir=None) -> Path:
    """Write the page from its committed inputs alone: the data (``figures_dir``/results.json), the
    report.json it names, and the notes (``notes_dir``, default: the folder the data names)."""
    results_path = Path(results_path)
    base, data_path = results_path.parent, _figures_dir(results_path, figures_dir) / DATA_NAME
    try:
        data = json.loads(data_path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as e:
        raise ReportError(f"results: no page data to rebuild from ({data_path}: {e})") from None
    if notes_dir is None and data.get("notes") is not None:
        notes_dir = base / data["notes"]
    notes = read_notes(notes_dir) if notes_dir is not None else {}
    results_path.write_text(render_results(data, base, notes), encoding="utf-8")
    return results_path
