"""``python -m calligraphy.tools.ship_writer RUN --name NAME --command "python train.py ..." --commit SHA``:
a finished run's actor into the package as a shipped writer (``calligraphy/pretrained/NAME/``:
model.safetensors + config.json), its card holding how it was trained and the fidelity the shipped
file itself gives, measured here: on the whole test split and on the fixed subset a test re-measures.
"""

from __future__ import annotations

import argparse
import datetime
import json
import sys
from pathlib import Path

from calligraphy.core.machine import describe
from calligraphy.core.run_files import POLICY, SUMMARY, RunFolderError, check_run_folder
from calligraphy.core.safe_load import LoadError, load_tensors
from calligraphy.eval.writer import writer_fidelity
from calligraphy.nets.pretrained import SHIPPED, load_pretrained, save_pretrained

SUBSET_PER_CLASS = 30  # the fixed subset of the card's second figure: small enough for a unit test on a CPU


def _training(folder: Path) -> dict:
    summary = json.loads((folder / SUMMARY).read_text())
    if summary.get("stopped_by") not in ("max_iterations", "terminal_threshold"):
        raise RunFolderError(f"{folder} did not finish training (stopped by {summary.get('stopped_by')!r})")
    return {"training_wall_s": summary.get("wall_s"), "trained_device": summary.get("device")}


def ship(run: Path, name: str, card: dict, out_root: Path = SHIPPED) -> dict:
    folder = check_run_folder(run, need=(POLICY, SUMMARY))
    state = load_tensors(folder / POLICY, what="policy")
    card = {"name": name, **card, **_training(folder)}
    target = save_pretrained(state, out_root / name, card)
    policy = load_pretrained(target)  # the figures are the shipped file's own
    full, subset = writer_fidelity(policy), writer_fidelity(policy, SUBSET_PER_CLASS)
    card |= {
        "fidelity_iou": full["all"]["iou"],
        "fidelity_per_class": {k: v["iou"] for k, v in full.items() if k != "all"},
        "test_strokes": full["all"]["n"],
        "subset": {"per_class": SUBSET_PER_CLASS, "n": subset["all"]["n"], "fidelity_iou": subset["all"]["iou"]},
        "measured_with": f"python -m calligraphy.eval writer {name} --json (and --per-class {SUBSET_PER_CLASS})",
        "measured_on": describe("cpu"),
        "measured_date": datetime.date.today().isoformat(),
    }
    save_pretrained(state, target, card)
    return card


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m calligraphy.tools.ship_writer", description=__doc__)
    p.add_argument("run", type=Path, help="a finished run folder of train.py")
    p.add_argument("--name", required=True)
    p.add_argument("--command", required=True, help="the command that trained the run")
    p.add_argument("--commit", required=True, help="the commit it was trained at")
    p.add_argument("--trained-on", required=True, help="the machine it was trained on, e.g. '2-core AMD EPYC CPU'")
    p.add_argument("--out-root", type=Path, default=SHIPPED)
    a = p.parse_args(argv)
    card = {"command": a.command, "commit": a.commit, "trained_on": a.trained_on}
    try:
        card = ship(a.run, a.name, card, a.out_root)
    except (RunFolderError, LoadError, OSError, json.JSONDecodeError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    print(json.dumps(card, indent=1, ensure_ascii=False))
    return 0


if __name__ == "__main__":
    sys.exit(main())
