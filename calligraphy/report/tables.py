"""Tables 2 and 3 of the paper, generalised: stroke class (rows) x method (columns), one table per
metric, each cell the mean and 95% interval over seeds, with the real-vs-real floor beside them."""

from __future__ import annotations

from dataclasses import dataclass

from calligraphy.core.stats import mean_ci
from calligraphy.data import STROKE_TYPES
from calligraphy.report.document import Cell, Heading, Para, Table

__all__ = [
    "METRICS",
    "Metric",
    "aggregate",
    "class_names",
    "fmt",
    "format_cell",
    "metric_table",
    "seeds_label",
    "table_blocks",
]


@dataclass(frozen=True)
class Metric:
    id: str
    label: str
    field: str  # the key in an eval.json row
    better: str  # "lower" or "higher"
    end: str = "end"  # the eval.json sections: trained actor, untrained actor, reference
    start: str = "start"
    reference: str = "floor"
    reference_label: str = "floor (real vs real)"
    extra_references: tuple[tuple[str, str], ...] = ()  # more (eval.json section, column label) beside the reference


# Inception FID first: it is the paper's metric (Tables 2 and 3).  Key names: calligraphy/eval/metrics.py
METRICS = (
    Metric("fid_inception", "Inception FID", "fid_inception", "lower"),
    Metric("fid_stroke", "Stroke-feature FID", "fid_stroke", "lower"),
    Metric("kid_inception", "Inception KID", "kid_inception_mean", "lower"),
    Metric("kid_stroke", "Stroke-feature KID", "kid_stroke_mean", "lower"),
    Metric(
        "precision_stroke",
        "Stroke-feature precision (share of written strokes on the real strokes' manifold)",
        "precision_stroke",
        "higher",
    ),
    Metric(
        "recall_stroke",
        "Stroke-feature recall (share of real strokes on the written strokes' manifold; low: mode collapse)",
        "recall_stroke",
        "higher",
    ),
    Metric(
        "iou",
        "Fidelity IoU (held-out strokes written from their images)",
        "iou",
        "higher",
        end="fidelity_end",
        start="fidelity_start",
        reference="fidelity_oracle",
        reference_label="oracle waypoints",
        extra_references=(("fidelity_fit", "fit (per-image gradient descent)"),),
    ),
)


def _value(run, section: str, cls: str, field: str):
    row = (run.eval.get(section) or {}).get(cls) or {}
    return row.get(field)


def class_names(runs, classes) -> dict[str, str]:
    """code -> Chinese name, from eval.json (it carries them) or else the data set's table."""
    names = {}
    for c in classes:
        for r in runs:
            for section in ("end", "start", "fidelity_end"):
                n = ((r.eval.get(section) or {}).get(c) or {}).get("name")
                if n:
                    names[c] = n
                    break
            if c in names:
                break
        if c not in names and c != "all":
            names[c] = STROKE_TYPES[c].name if c in STROKE_TYPES else ""
    return names


def aggregate(runs_by_method: dict[str, list], classes: list[str], metrics=METRICS) -> dict:
    """metric id -> {"label", "better", "field", "reference_label", "end"/"start": {method: {class:
    mean_ci}}, "reference": {class: mean_ci over every run}, "best": {class: [methods]}}.
    A metric no run has is left out (e.g. the Inception FID when no run computed it)."""
    all_runs = [r for rs in runs_by_method.values() for r in rs]
    out = {}
    for m in metrics:
        entry = {"label": m.label, "field": m.field, "better": m.better, "reference_label": m.reference_label}
        for role, section in (("end", m.end), ("start", m.start)):
            entry[role] = {
                method: {c: mean_ci(_value(r, section, c, m.field) for r in rs) for c in classes}
                for method, rs in runs_by_method.items()
            }
        # the floor depends on the data, not the method: one average over all runs
        entry["reference"] = {c: mean_ci(_value(r, m.reference, c, m.field) for r in all_runs) for c in classes}
        entry["extra_references"] = {
            label: {c: mean_ci(_value(r, section, c, m.field) for r in all_runs) for c in classes}
            for section, label in m.extra_references
            if any(_value(r, section, "all", m.field) is not None for r in all_runs)
        }
        if not any(s["n"] for per in entry["end"].values() for s in per.values()):
            continue
        pick = min if m.better == "lower" else max
        entry["best"] = {}
        for c in classes:
            means = {
                method: entry["end"][method][c]["mean"] for method in runs_by_method if entry["end"][method][c]["n"]
            }
            # a "best" needs something to beat: with one method with a value, nothing is bold
            best = pick(means.values()) if len(means) > 1 else None
            entry["best"][c] = [k for k, v in means.items() if best is not None and v == best]
        out[m.id] = entry
    return out


def fmt(x: float | None) -> str:
    if x is None:
        return "–"
    a = abs(x)
    if a >= 100:
        return f"{x:.1f}"
    if a >= 1:
        return f"{x:.2f}"
    return f"{x:#.3g}".rstrip(".")  # '#' keeps trailing zeros (0.230, not 0.23): columns read alike


def format_cell(s: dict, n_runs: int | None = None) -> str:
    """ "mean ± half-width"; one value: "value (n=1)"; fewer values than runs: the n is shown."""
    if not s["n"]:
        return "–"
    if s["n"] == 1:
        return f"{fmt(s['mean'])} (n=1)"
    text = f"{fmt(s['mean'])} ± {fmt(s['half_width'])}"
    return text if n_runs is None or s["n"] == n_runs else f"{text} (n={s['n']})"


def _row_label(c: str, names: dict) -> str:
    return "all" if c == "all" else f"{c} {names.get(c, '')}".strip()


def seeds_label(m: str, n: int) -> str:
    return f"{m} ({n} seed{'s' * (n != 1)})"


def metric_table(e: dict, n_runs: dict[str, int], classes: list[str], names: dict, role: str = "end", caption=None):
    """One metric's table: stroke class (rows) x method, then its reference and extra references;
    ``e`` is one entry of aggregate() (or of a report.json's "metrics"), ``role`` "end" or "start"
    (bold, the best method per row, only for "end")."""
    extra = e.get("extra_references", {})
    header = ["stroke class"] + [seeds_label(m, n) for m, n in n_runs.items()] + [e["reference_label"], *extra]
    rows = []
    for c in classes:
        row = [_row_label(c, names)]
        row += [Cell(format_cell(e[role][m][c], n_runs[m]), bold=role == "end" and m in e["best"][c]) for m in n_runs]
        row.append(format_cell(e["reference"][c]))
        row += [format_cell(cells[c]) for cells in extra.values()]
        rows.append(row)
    return Table(header, rows, caption=caption)


def table_blocks(agg: dict, runs_by_method: dict, classes: list[str], names: dict) -> list:
    blocks = []
    n_runs = {m: len(rs) for m, rs in runs_by_method.items()}
    for e in agg.values():
        blocks.append(Heading(3, f"{e['label']} — {e['better']} is better"))
        ref = e["reference_label"]
        end_caption = (
            f"Trained actor (end). Mean ± 95% interval half-width over seeds (Student t); bold: the best "
            f"method per row. {ref}: averaged over all runs."
        )
        blocks.append(metric_table(e, n_runs, classes, names, "end", end_caption))
        if any(s["n"] for per in e["start"].values() for s in per.values()):
            start_caption = (
                "Untrained actor (start: after GAN pre-training, before the first actor-critic update), "
                "same runs; – where a method has no start actor."
            )
            blocks.append(metric_table(e, n_runs, classes, names, "start", start_caption))
    missing = [m.label for m in METRICS if m.id not in agg]
    if missing:
        blocks.append(
            Para(
                "Not computed in any run: " + ", ".join(missing) + " (the Inception metrics need "
                "`python -m calligraphy.eval RUN --inception`, or `eval.inception=true` when training)."
            )
        )
    return blocks
