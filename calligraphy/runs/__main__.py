"""``python -m calligraphy.runs [FOLDER ...] [--json]``: the runs below each folder (default: outputs/ and
multirun/ here), one line each: state, progress, where, the age of its status, the folder."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from calligraphy.runs import list_runs


def duration(seconds) -> str:
    if seconds is None:
        return "-"
    seconds = int(seconds)
    return (
        f"{seconds // 3600}h{seconds % 3600 // 60:02d}m" if seconds >= 3600 else f"{seconds // 60}m{seconds % 60:02d}s"
    )


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m calligraphy.runs", description=__doc__)
    p.add_argument("folders", nargs="*", help="where to look (default: outputs and multirun)")
    p.add_argument("--json", action="store_true")
    a = p.parse_args(argv)
    roots = [Path(f) for f in a.folders] or [Path(d) for d in ("outputs", "multirun") if Path(d).is_dir()]
    missing = [str(r) for r in roots if not r.is_dir()]
    if missing:
        print(f"error: {missing[0]} is not a folder", file=sys.stderr)
        return 1
    rows = list_runs(roots)
    if a.json:
        print(json.dumps(rows, indent=1))
        return 0
    for r in rows:
        progress = "-" if r["progress"] is None else f"{100 * r['progress']:.0f}%"
        where = r["where"] or "-"
        print(f"{r['state']:<11} {progress:>5}  {where:<36} status {duration(r['age_s'])} ago  {r['folder']}")
    if not rows:
        print("no runs")
    return 0


if __name__ == "__main__":
    sys.exit(main())
