"""Comparisons of mean ± 95% interval cells: which is better, whether the intervals overlap, and a
stroke's method ordering beside the paper's, in words."""

from __future__ import annotations

from itertools import combinations

from calligraphy.report.paper_tables import METHOD_LABELS
from calligraphy.report.tables import fmt

__all__ = ["compare", "order_line", "ordering", "overlap", "verdict"]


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
