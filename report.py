"""Results report: ``python report.py FOLDER [FOLDER ...] [--out DIR] [--screenshot PNG]
[--results RESULTS.md [--machine TEXT] [--notes DIR] [--figures DIR]]``, or, with no FOLDER,
``python report.py --results RESULTS.md [--notes DIR] [--figures DIR]``.

Each FOLDER is a run folder, a Hydra multirun folder, or any folder holding run folders (searched
for folders with config.yaml and eval.json).  Writes report.md (+ its PNGs), report.html (one
self-contained page) and report.json to DIR (default FOLDER/report).  With --results, also the
repository's results page: the paper's Tables 2 and 3 beside ours, orderings, fidelity, start vs
end, links to the report, one stroke grid and the page's data (results.json) in --figures (default
docs/results beside it), the notes of --notes (one <place>.md per named place) inserted.  Without
FOLDER the page is rebuilt from those committed inputs alone.
"""

from __future__ import annotations

import argparse
import os
import shlex
import sys
from pathlib import Path

from calligraphy.report import ReportError, build_report
from calligraphy.report.browser import screenshot
from calligraphy.report.notes import PLACES, read_notes
from calligraphy.report.results import build_results, rebuild_results


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python report.py", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("folders", nargs="*")
    p.add_argument("--out", default=None, help="output folder (default: FOLDER/report of the first folder)")
    p.add_argument(
        "--screenshot", default=None, metavar="PNG", help="also a headless-Chromium screenshot of report.html"
    )
    p.add_argument("--window", default="1200,2000", help="screenshot window W,H in pixels (default 1200,2000)")
    p.add_argument(
        "--results", default=None, metavar="PATH", help="also write this results document (Markdown), e.g. RESULTS.md"
    )
    p.add_argument(
        "--machine", default=None, metavar="TEXT", help='the machine, for the results header, e.g. "NVIDIA H100 80GB"'
    )
    p.add_argument(
        "--notes", default=None, metavar="DIR", help=f"the results' hand-written parts: {', '.join(PLACES)} (.md)"
    )
    p.add_argument(
        "--figures",
        default=None,
        metavar="DIR",
        help="where the results' figure and data are (default: docs/results beside PATH)",
    )
    return p


def public_command(argv: list[str], folders: list[str]) -> str:
    """The command as a user would type it anywhere: the run folders, which are not in the
    repository, under RUNS_DIR (their common folder) rather than this machine's path."""
    top = os.path.commonpath([str(Path(f).resolve()) for f in folders])

    def public(arg: str) -> str:
        rel = Path(os.path.relpath(Path(arg).resolve(), top)).as_posix()
        return "RUNS_DIR" if rel == "." else f"RUNS_DIR/{rel}"

    return "python report.py " + shlex.join(public(a) if a in folders else a for a in argv)


def _screenshot(html: Path, png: str, window: str) -> int:
    try:
        w, h = (int(v) for v in window.split(","))
        print(f"screenshot -> {screenshot(html, png, (w, h))}")
    except (RuntimeError, ValueError) as e:
        print(f"error: screenshot: {e}", file=sys.stderr)
        return 1
    return 0


def _report(a, argv: list[str], notes: dict) -> int:
    try:
        paths = build_report(a.folders, a.out)
    except ReportError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    for path, state in paths["unfinished"]:
        print(f"warning: left out {path}: not finished ({state})", file=sys.stderr)
    print(f"{len(paths['runs'])} runs -> {paths['markdown']}, {paths['html']}, {paths['json']}")
    if a.results:
        res = build_results(
            a.folders,
            a.results,
            paths,
            command=public_command(argv, a.folders),
            machine=a.machine,
            notes=notes,
            notes_dir=a.notes,
            figures_dir=a.figures,
        )
        print(f"results -> {res['results']}, {res['data']}" + "".join(f", {f}" for f in res["figures"]))
    return _screenshot(paths["html"], a.screenshot, a.window) if a.screenshot else 0


def main(argv=None) -> int:
    p = _parser()
    argv = sys.argv[1:] if argv is None else list(argv)
    a = p.parse_args(argv)
    if not a.folders and not a.results:
        p.error("give run folders, or --results to rebuild the results page from its committed inputs")
    try:
        notes = read_notes(a.notes) if a.notes is not None else {}
    except ReportError as e:
        print(f"error: --notes: {e}", file=sys.stderr)
        return 2
    if a.folders:
        return _report(a, argv, notes)
    try:
        print(f"results -> {rebuild_results(a.results, a.notes, a.figures)}")
    except ReportError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
