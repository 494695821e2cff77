"""The hand-written parts of RESULTS.md: one Markdown file per named place of the page
(``docs/results_notes/<place>.md``), inserted verbatim except for their table lines.

A notes file holds prose, never a table: where a table goes it holds a placeholder line, and the
table is generated from committed data, so no measured number of a table is typed by hand:

- ``<!-- table: metric REPORT_JSON METRIC -->``: the trained actors' table of one metric (stroke
  class x method, then the reference columns) from a report folder's report.json;
- ``<!-- table: metric REPORT_JSON METRIC + CSV -->``: the same with the CSV's columns beside it,
  its rows matched on their first column (the class code);
- ``<!-- table: csv CSV [align=lrr] -->``: a table of measured rows whose run folders are not
  kept, its header the CSV's first row; a cell that is wholly ``**...**`` is bold;
- ``<!-- table: writers FOLDER -->``: the shipped writers' cards (``FOLDER/<name>/config.json``,
  calligraphy/nets/pretrained.py): command, commit, machine, training time and fidelity of each.

Paths are relative to the results page's folder.
"""

from __future__ import annotations

import csv
import json
import re
from dataclasses import replace
from pathlib import Path

from calligraphy.core.run_files import RunFolderError
from calligraphy.nets.pretrained import read_card
from calligraphy.report.document import Cell, Para, Table
from calligraphy.report.runs import ReportError
from calligraphy.report.tables import metric_table

__all__ = ["PLACES", "note_blocks", "read_notes"]

# the named places of RESULTS.md, in page order: after the start-vs-end tables the two learner
# sections, and the discussion after the report's links and figure
PLACES = ("learners", "all_types", "writers", "discussion")
PLACEHOLDER = re.compile(r"^<!-- table: (metric|csv|writers) (.+?) -->$", re.MULTILINE)
TABLE_LINE = re.compile(r"^\|.*\|$", re.MULTILINE)


def read_notes(folder) -> dict[str, str]:
    """place -> its notes text, for the places that have a file in ``folder``.  A folder that is
    missing, a file that names no place, or a notes file with a table is an error: each would lose
    or hand-type a part of the page without a word."""
    folder = Path(folder)
    if not folder.is_dir():
        raise ReportError(f"notes: {folder} is not a folder (one <place>.md per place: {', '.join(PLACES)})")
    unknown = sorted(p.name for p in folder.glob("*.md") if p.stem not in PLACES)
    if unknown:
        raise ReportError(f"notes: {', '.join(unknown)} in {folder} name no place of the page ({', '.join(PLACES)})")
    notes = {p: (folder / f"{p}.md").read_text(encoding="utf-8") for p in PLACES if (folder / f"{p}.md").is_file()}
    for place, text in notes.items():
        if TABLE_LINE.search(text):
            raise ReportError(f"notes: {folder / place}.md holds a table; put its rows in a CSV and a placeholder")
    return notes


def _cell(text: str) -> Cell:
    bold = len(text) > 4 and text.startswith("**") and text.endswith("**") and "**" not in text[2:-2]
    return Cell(text[2:-2], bold=True) if bold else Cell(text)


def _read_csv(path: Path) -> list[list[str]]:
    try:
        with path.open(encoding="utf-8", newline="") as f:
            return [row for row in csv.reader(f) if row]
    except OSError as e:
        raise ReportError(f"notes: table data {path}: {e}") from None


def _csv_table(args: str, base: Path) -> Table:
    path, *opts = args.split()
    options = dict(o.split("=", 1) for o in opts)
    header, *rows = _read_csv(base / path)
    return Table(header, [[_cell(c) for c in row] for row in rows], align=options.get("align"))


def _metric_table(args: str, base: Path) -> Table:
    report_path, metric, *extra = args.split()
    try:
        report = json.loads((base / report_path).read_text(encoding="utf-8"))
        entry = report["metrics"][metric]
    except (OSError, ValueError, KeyError) as e:
        raise ReportError(f"notes: {report_path} has no metric {metric} ({type(e).__name__}: {e})") from None
    n_runs = {m: v["n_runs"] for m, v in report["methods"].items()}
    classes, names = list(report["classes"]), report["classes"]
    table = metric_table(entry, n_runs, classes, names)
    if extra:  # "+ CSV": its columns beside the metric's, row by row on the class code
        header, *rows = _read_csv(base / extra[1])
        by_class = {row[0]: row[1:] for row in rows}
        rows = [
            row + [_cell(v) for v in by_class.get(c, ["–"] * (len(header) - 1))] for c, row in zip(classes, table.rows)
        ]
        table = replace(table, header=table.header + header[1:], rows=rows)
    return table


def _writers_table(args: str, base: Path) -> Table:
    header = ["writer", "classes", "command", "commit", "trained on", "training (s)", "test strokes", "fidelity IoU"]
    rows = []
    for path in sorted((base / args.strip()).glob("*/config.json")):
        try:
            card = read_card(path.parent)
            row = [card["name"], " ".join(card["fidelity_per_class"]), f"`{card['command']}`", card["commit"]]
            row += [card["trained_on"], f"{card['training_wall_s']:,.0f}", str(card["test_strokes"])]
            rows.append([Cell(c) for c in row + [f"{card['fidelity_iou']:.4f}"]])
        except (RunFolderError, KeyError, TypeError) as e:
            raise ReportError(f"notes: writer card {path}: {type(e).__name__}: {e}") from None
    if not rows:
        raise ReportError(f"notes: no writer cards under {base / args.strip()}")
    return Table(header, rows, align="lllllrrr")


TABLES = {"metric": _metric_table, "csv": _csv_table, "writers": _writers_table}


def note_blocks(text: str, base: Path) -> list:
    """The notes text as blocks: its prose as paragraphs, each placeholder as the table it names."""
    blocks, at = [], 0
    for m in PLACEHOLDER.finditer(text):
        prose = text[at : m.start()].strip("\n")
        if prose:
            blocks.append(Para(prose))
        blocks.append(TABLES[m.group(1)](m.group(2), Path(base)))
        at = m.end()
    rest = text[at:].strip("\n")
    return blocks + ([Para(rest)] if rest else [])
