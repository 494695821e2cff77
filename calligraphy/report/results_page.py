"""The generated sections of RESULTS.md, as document blocks: the header, the paper's Tables 2 and 3
beside ours with the orderings per stroke, the fidelity tables and start vs end.

They are rendered from plain data, a report.json's runs and metrics (``Page``), never from run
folders, so the page can be rebuilt from what the repository holds.
"""

from __future__ import annotations

from dataclasses import dataclass

from calligraphy.core.stats import mean_ci
from calligraphy.report.document import Bullets, Cell, Heading, Para, Table
from calligraphy.report.orderings import order_line, verdict
from calligraphy.report.paper_tables import METHOD_LABELS, STROKE_CLASSES, TABLES
from calligraphy.report.tables import Metric, fmt, format_cell

__all__ = ["WAYPOINT", "Page", "fidelity_blocks", "header_blocks", "label", "paper_table_blocks", "start_end_blocks"]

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
START_END = (("fid_stroke", "Stroke-feature FID"), ("fid_inception", "Inception FID"), ("iou", "Fidelity IoU"))


@dataclass(frozen=True)
class Page:
    """What the generated sections are read from: report.json's runs (one record per run: method,
    seed, device, wall_s, total_wall_s) by method in the report's order, its classes with their
    names ("all" last), and aggregate()'s metrics (report.json's and the page's own)."""

    runs_by_method: dict[str, list[dict]]
    classes: list[str]
    names: dict[str, str]
    metrics: dict

    @property
    def n_runs(self) -> dict[str, int]:
        return {m: len(rs) for m, rs in self.runs_by_method.items()}

    def cell(self, mid: str, role: str, m: str, c: str) -> dict:
        return self.metrics.get(mid, {}).get(role, {}).get(m, {}).get(c, EMPTY)

    def class_label(self, c: str) -> str:
        return "all" if c == "all" else f"{c} {self.names.get(c, '')}".strip()


def label(m: str) -> str:
    return f"{m} ({METHOD_LABELS[m]})" if m in METHOD_LABELS else m


def _plural(n: int, word: str) -> str:
    return f"{n} {word}{'s' * (n != 1)}"


def _seconds(x: float | None) -> str:
    if x is None:
        return "–"
    return f"{x:.0f} s ({x / 3600:.2f} h)" if x >= 3600 else f"{x:.0f} s" if x >= 10 else f"{x:.2f} s"


# -- header ---------------------------------------------------------------------------------------
INTRO = (
    "Generated, not written: `python report.py --results RESULTS.md` rebuilds this page from what the "
    "repository holds: the tables from the report folders' report.json (`docs/report*/`) and from "
    "`docs/results/`, where the runs of a table are not kept (`docs/results/data/*.csv`, the measured "
    "rows); the paper's columns from `calligraphy/report/paper_tables.py`; the prose from "
    "`docs/results_notes/*.md`, inserted at named places. The command below, over the run folders, "
    "writes all of them anew."
)


def _facts(meta: dict, page: Page) -> Bullets:
    runs = [r for rs in page.runs_by_method.values() for r in rs]
    devices = sorted({str(r["device"]) for r in runs if r.get("device") is not None})
    total = [r.get("total_wall_s") for r in runs]
    have_total = [t for t in total if t is not None]
    command = f"Command: `{meta['command']}`"
    if "RUNS_DIR" in meta["command"]:
        command += " (RUNS_DIR: the folder the runs were written to; run folders are not in the repository)"
    return Bullets(
        [
            command,
            f"Date: {meta['date']}",
            f"Machine: {meta.get('machine') or 'not given (--machine)'}; device in the runs' summary.json: "
            f"{', '.join(devices) or '–'}",
            f"Wall time: {_seconds(sum(have_total) if have_total else None)} in all, training and evaluation of "
            f"{_plural(len(have_total), 'run')} (summary.json `total_wall_s`)"
            + (f"; {len(total) - len(have_total)} runs without it" if len(have_total) < len(total) else ""),
        ]
    )


def _methods(page: Page) -> list:
    items = []
    for m, rs in page.runs_by_method.items():
        w = mean_ci(r.get("wall_s") for r in rs)
        t = mean_ci(r.get("total_wall_s") for r in rs)
        items.append(
            f"{label(m)}: {_plural(len(rs), 'run')}, seeds {', '.join(str(r['seed']) for r in rs)}; "
            f"per run: training {format_cell(w)} s, training + evaluation {format_cell(t)} s"
        )
    n = sum(page.n_runs.values())
    return [
        Para(f"{n} runs, {len(page.runs_by_method)} methods (per run: mean ± 95% interval over its runs):"),
        Bullets(items),
    ]


def _runs_table(page: Page) -> Table:
    rows = [
        [m, str(r["seed"]), str(r.get("device") or "–"), fmt(r.get("wall_s")), fmt(r.get("total_wall_s"))]
        for m, rs in page.runs_by_method.items()
        for r in rs
    ]
    return Table(
        ["method", "seed", "device", "training s", "total s"],
        rows,
        align="lrlrr",
        caption="Per run (summary.json `wall_s`: training; `total_wall_s`: training + evaluation).",
    )


def _stroke_classes(page: Page) -> Para:
    return Para(
        "Stroke classes: the paper's tables number the strokes 1 to 6 without naming them (Fig. 7 "
        "labels them 1 to 6). Here Stroke i is read as the i-th class of conf/data/default.yaml, "
        f"[{', '.join(STROKE_CLASSES)}] = {', '.join(page.names.get(c, c) for c in STROKE_CLASSES)}: "
        "a reading, not something the paper states. The paper's numbers are a reference, not results "
        "of this code (" + "; ".join(f"{t}: section {spec['section']}" for t, spec in TABLES.items()) + ")."
    )


def header_blocks(meta: dict, page: Page) -> list:
    """Title, how the page is made, the command, date, machine and wall time, the runs per method."""
    blocks = [Heading(1, "Results"), Para(INTRO), _facts(meta, page), *_methods(page), _runs_table(page)]
    if meta.get("unevaluated"):
        blocks.append(Para(f"Left out: {meta['unevaluated']} run folders without eval.json."))
    return blocks + [_stroke_classes(page)]


# -- the paper's tables ---------------------------------------------------------------------------
def _fid_metric(page: Page, methods: list[str]) -> str:
    """Inception FID (the paper's metric) when every method of the table that has runs has it, else
    the stroke-feature FID."""

    def has(mid, m):
        return any(page.cell(mid, "end", m, c)["n"] for c in STROKE_CLASSES)

    present = [m for m in methods if has("fid_stroke", m) or has("fid_inception", m)]
    if present and "fid_inception" in page.metrics and all(has("fid_inception", m) for m in present):
        return "fid_inception"
    return "fid_stroke"


def _paper_intro(page: Page, mid: str, mlabel: str, methods: list[str]) -> Para:
    others = [
        m
        for m in methods
        if mid == "fid_stroke" and any(page.cell("fid_inception", "end", m, c)["n"] for c in STROKE_CLASSES)
    ]
    note = (
        f" {', '.join(f'`{m}`' for m in others)} also {'has' if len(others) == 1 else 'have'} an Inception FID, "
        "not every method here does: see report.md."
        if others
        else ""
    )
    return Para(
        f"Ours: {mlabel} of the strokes the trained actor writes against the training set, mean ± 95% "
        f"interval over seeds; lower is better; bold: the lowest of ours per row. The paper reports one "
        f"number per cell (Inception FID, no interval).{note}"
    )


def _paper_header(methods: list[str], n_runs: dict, mlabel: str) -> list[str]:
    header = ["paper's row", "our class"]
    for m in methods:
        lab, n = METHOD_LABELS.get(m, m), n_runs.get(m, 0)
        header += [f"{lab}: paper", f"{lab}: ours, {mlabel} ({_plural(n, 'seed')})" if n else f"{lab}: ours (no runs)"]
    return header + [f"floor (real vs real), {mlabel}"]


def _paper_rows(page: Page, paper: dict, mid: str) -> list[list]:
    methods, n_runs = list(paper), page.n_runs
    rows = []
    for i, c in enumerate(list(STROKE_CLASSES) + ["all"]):
        ours = {m: page.cell(mid, "end", m, c) for m in methods}
        have = [m for m in methods if ours[m]["n"]]
        best = min((ours[m]["mean"] for m in have), default=None) if len(have) > 1 else None
        row = [f"Stroke {i + 1}" if c != "all" else "–", f"{c} {page.names.get(c, '')}".strip()]
        for m in methods:
            row += [
                f"{paper[m][i]:.2f}" if c != "all" else "–",
                Cell(
                    format_cell(ours[m], n_runs.get(m, 0)),
                    bold=best is not None and ours[m]["n"] > 0 and ours[m]["mean"] == best,
                ),
            ]
        row.append(format_cell(page.metrics.get(mid, {}).get("reference", {}).get(c, EMPTY)))
        rows.append(row)
    return rows


def _orderings(name: str, page: Page, paper: dict, mid: str, mlabel: str) -> list:
    methods = list(paper)
    lines, status = [], []
    for i, c in enumerate(STROKE_CLASSES):
        ours = {m: page.cell(mid, "end", m, c) for m in methods}
        text, s = order_line(i + 1, c, page.names, {m: paper[m][i] for m in methods}, ours)
        lines.append(text)
        status.append(s)
    same = [f"{i + 1}" for i, s in enumerate(status) if s == "same"]
    diff = [f"{i + 1}" for i, s in enumerate(status) if s == "differs"]
    summary = (
        f"Same order as the paper in {len(same)} of {len(status)} strokes"
        + (f" ({', '.join(same)})" if same else "")
        + f"; differs in {len(diff)}"
        + (f" ({', '.join(diff)})" if diff else "")
        + (f"; {len(status) - len(same) - len(diff)} without data" if len(same) + len(diff) < len(status) else "")
        + "."
    )
    heading = Heading(3, f"{name}: method ordering per stroke, the paper's vs ours ({mlabel})")
    return [heading, Bullets(lines), Para(summary)]


def paper_table_blocks(name: str, spec: dict, page: Page) -> list:
    """One of the paper's tables beside ours, and the method ordering per stroke against the paper's."""
    paper = spec["values"]
    mid = _fid_metric(page, list(paper))
    mlabel = page.metrics.get(mid, {}).get("label", "Stroke-feature FID")
    header = _paper_header(list(paper), page.n_runs, mlabel)
    return [
        Heading(2, f"{name}: FID per stroke, the paper's and ours (paper section {spec['section']})"),
        _paper_intro(page, mid, mlabel, list(paper)),
        Table(header, _paper_rows(page, paper, mid), align="ll" + "r" * (len(header) - 2)),
        *_orderings(name, page, paper, mid, mlabel),
    ]


# -- fidelity, start vs end -----------------------------------------------------------------------
def _method_table(page: Page, mid: str, reference: bool) -> Table:
    e, n_runs = page.metrics[mid], page.n_runs
    header = ["class"] + [f"{label(m)}, {_plural(n, 'seed')}" for m, n in n_runs.items()]
    if reference:
        header += [e["reference_label"], *e.get("extra_references", {})]
    rows = []
    for c in page.classes:
        row = [page.class_label(c)]
        row += [Cell(format_cell(e["end"][m][c], n_runs[m]), bold=m in e["best"][c]) for m in n_runs]
        if reference:
            row.append(format_cell(e["reference"][c]))
            row += [format_cell(cells[c]) for cells in e.get("extra_references", {}).values()]
        rows.append(row)
    return Table(header, rows)


def fidelity_blocks(page: Page) -> list:
    blocks = [Heading(2, "Fidelity: writing held-out test strokes from their images")]
    if "iou" not in page.metrics:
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
    blocks.append(_method_table(page, "iou", reference=True))
    if WAYPOINT.id in page.metrics:
        blocks.append(
            Para(
                'Waypoint distance to the oracle (eval.json `fidelity_end[class]["waypoint_dist"]`): mean '
                "per-waypoint Euclidean distance in (u, v, z) between the actor's waypoints and the oracle's; "
                "lower is better (the oracle's own is 0)."
            )
        )
        blocks.append(_method_table(page, WAYPOINT.id, reference=False))
    return blocks


def _start_end_table(page: Page, mid: str, title: str, verdicts: dict[str, list[str]]) -> Table:
    e, n_runs = page.metrics[mid], page.n_runs
    rows = []
    for m in page.runs_by_method:
        s, t = e["start"][m]["all"], e["end"][m]["all"]
        v = verdict(s, t, e["better"])
        verdicts[m].append(f"{title} {v}")
        rows.append([label(m), format_cell(s, n_runs[m]), format_cell(t, n_runs[m]), v])
    return Table(
        ["method", "start", "end", "end better than start?"],
        rows,
        align="lrrl",
        caption=f"{title} ({e['better']} is better).",
    )


def start_end_blocks(page: Page) -> list:
    blocks = [
        Heading(2, "Start vs end: did training improve anything?"),
        Para(
            "Start: the untrained actor (after GAN pre-training, before the first actor-critic update); end: "
            "the trained actor; the same runs, all classes together (`all`), mean ± 95% interval over seeds. "
            '"yes" needs the end better in mean and the two intervals apart.'
        ),
    ]
    verdicts = {m: [] for m in page.runs_by_method}
    for mid, title in START_END:
        if mid in page.metrics:
            blocks.append(_start_end_table(page, mid, title, verdicts))
        else:
            blocks.append(Para(f"{title}: computed in no run."))
    blocks.append(Para("Verdict per method, end better than start:"))
    blocks.append(Bullets([f"{label(m)}: " + "; ".join(v) for m, v in verdicts.items()]))
    return blocks
