"""Results report: ``python report.py FOLDER [FOLDER ...] [--out DIR] [--screenshot PNG]
[--results RESULTS.md [--machine TEXT] [--notes FILE] [--figures DIR]]``.

Each FOLDER is a run folder, a Hydra multirun folder, or any folder holding run folders (searched
for folders with config.yaml and eval.json).  Writes report.md (+ its PNGs), report.html (one
self-contained page) and report.json to DIR (default FOLDER/report).  With --results, also the
repository's results page: the paper's Tables 2 and 3 beside ours, orderings, fidelity, start vs
end, links to the report, one stroke grid copied to --figures (default docs/results beside it).
"""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

from calligraphy.report import ReportError, build_report


def main(argv=None) -> int:
    p = argparse.ArgumentParser(
        prog="python report.py", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("folders", nargs="+")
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
        "--notes", default=None, metavar="FILE", help="Markdown inserted verbatim under the results' Discussion"
    )
    p.add_argument(
        "--figures",
        default=None,
        metavar="DIR",
        help="where the results' figure is copied (default: docs/results beside PATH)",
    )
    argv = sys.argv[1:] if argv is None else list(argv)
    a = p.parse_args(argv)
    notes = None
    if a.notes is not None:
        try:
            notes = Path(a.notes).read_text(encoding="utf-8")
        except OSError as e:
            print(f"error: --notes: {e}", file=sys.stderr)
            return 2
    try:
        paths = build_report(a.folders, a.out)
    except ReportError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    for path, state in paths["unfinished"]:
        print(f"warning: left out {path}: not finished ({state})", file=sys.stderr)
    print(f"{len(paths['runs'])} runs -> {paths['markdown']}, {paths['html']}, {paths['json']}")
    if a.results:
        from calligraphy.report.results import build_results

        res = build_results(
            a.folders,
            a.results,
            paths,
            command="python report.py " + shlex.join(argv),
            machine=a.machine,
            notes=notes,
            figures_dir=a.figures,
        )
        print(f"results -> {res['results']}" + "".join(f", {f}" for f in res["figures"]))
    if a.screenshot:
        from calligraphy.report.browser import screenshot

        try:
            w, h = (int(v) for v in a.window.split(","))
            print(f"screenshot -> {screenshot(paths['html'], a.screenshot, (w, h))}")
        except (RuntimeError, ValueError) as e:
            print(f"error: screenshot: {e}", file=sys.stderr)
            return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
