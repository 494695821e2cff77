"""Results report: ``python report.py FOLDER [FOLDER ...] [--out DIR] [--screenshot PNG]``.

Each FOLDER is a run folder, a Hydra multirun folder, or any folder holding run folders (searched
for folders with config.yaml and eval.json).  Writes report.md (+ its PNGs), report.html (one
self-contained page) and report.json to DIR (default FOLDER/report).
"""

from __future__ import annotations

import argparse
import sys

from calligraphy.report import ReportError, build_report


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python report.py", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("folders", nargs="+")
    p.add_argument("--out", default=None, help="output folder (default: FOLDER/report of the first folder)")
    p.add_argument("--screenshot", default=None, metavar="PNG", help="also a headless-Chromium screenshot of report.html")
    p.add_argument("--window", default="1200,2000", help="screenshot window W,H in pixels (default 1200,2000)")
    a = p.parse_args(argv)
    try:
        paths = build_report(a.folders, a.out)
    except ReportError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"{len(paths['runs'])} runs -> {paths['markdown']}, {paths['html']}, {paths['json']}")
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
