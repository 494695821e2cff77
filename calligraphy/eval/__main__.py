"""``python -m calligraphy.eval <run folder> [--inception] --json``: per-class metrics of a trained run;
``python -m calligraphy.eval characters [RUN] [--method oracle] --json``: whole characters (eval/characters.py);
``python -m calligraphy.eval images FOLDER [--method refine] [--run RUN] --json``: character images (eval/images.py);
``python -m calligraphy.eval writer NAME [--per-class 30] --json``: a writer's fidelity on its test strokes (eval/writer.py)."""

from __future__ import annotations

import argparse
import json
import sys

from calligraphy.config.values import make_writer_config
from calligraphy.core.run_files import RunFolderError, check_run_folder
from calligraphy.core.run_status import status_note
from calligraphy.data import load_image_folder
from calligraphy.eval.characters import main as characters
from calligraphy.eval.fidelity import folder_fidelity
from calligraphy.eval.images import main as images
from calligraphy.eval.writer import main as writer
from calligraphy.run.evaluation import add_inception, evaluate_run
from calligraphy.run.folder import load_trainer


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {text!r}")
    return value


def _folder(a) -> dict:
    """The run's actor writing a folder's stroke images (preprocessed as the run's data were)."""
    trainer = load_trainer(a.run_dir, a.device)
    d = trainer.cfg.data
    try:
        ds = load_image_folder(
            a.folder,
            resolution=int(trainer.cfg.robot.resolution),
            normalisation=d.normalisation,
            margin=float(d.margin),
        )
        letters = [ds.classes[int(k)] for k in ds.labels]
        actor = trainer.nets["actor"].eval()
        rows = folder_fidelity(
            lambda x, y: actor(x, y),
            ds.images,
            letters,
            trainer.train_ds.classes,
            make_writer_config(trainer.cfg.robot),
            str(trainer.device),
        )
    except (ValueError, OSError) as e:
        raise RunFolderError(f"--folder: {e}") from None
    return {"run_dir": str(a.run_dir), "folder": str(a.folder), "fidelity": rows}


SUBCOMMANDS = {"characters": characters, "images": images, "writer": writer}


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] and argv[0] in SUBCOMMANDS:
        return SUBCOMMANDS[argv[0]](argv[1:])
    p = argparse.ArgumentParser(prog="python -m calligraphy.eval", description=__doc__)
    p.add_argument("run_dir")
    p.add_argument("--inception", action="store_true", help="add the TF-FID Inception-v3 FID (slow on a CPU)")
    p.add_argument(
        "--add-inception", action="store_true", help="only add the Inception FID/KID to eval.json, from written.pt"
    )
    p.add_argument(
        "--parts",
        default=None,
        help="with --add-inception: comma list of written.pt's actors to score (end, start; default all)",
    )
    p.add_argument("--device", default="cpu")
    p.add_argument("--samples-per-class", type=_positive_int, default=None)
    p.add_argument(
        "--folder",
        default=None,
        help="only the fidelity of the run's actor on a folder of class sub-folders of stroke images",
    )
    p.add_argument("--json", action="store_true")
    a = p.parse_args(argv)
    try:
        if a.folder is not None:
            out = _folder(a)
            print(
                json.dumps(out, ensure_ascii=False)
                if a.json
                else "\n".join(f"{k} IoU {v['iou']:.3f} (n={v['n']})" for k, v in out["fidelity"].items())
            )
            return 0
        if a.add_inception:
            out = add_inception(a.run_dir, device=a.device, parts=tuple(a.parts.split(",")) if a.parts else None)
        else:
            out = evaluate_run(a.run_dir, inception=a.inception, device=a.device, per_class=a.samples_per_class)
    except RunFolderError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    note = status_note(check_run_folder(a.run_dir))
    if note is not None:  # eval.json says how far it was trained ("trained"); say it here too
        print(f'warning: {note}; its "end" is the actor as it was then', file=sys.stderr)
    if a.json:
        print(json.dumps(out, ensure_ascii=False))
        return 0
    for part in ("end", "start", "floor"):
        if part in out:
            print(
                f"{part}: "
                + ", ".join(
                    f"{k} FID {v['fid_stroke']:.2f}" for k, v in out[part].items() if v.get("fid_stroke") is not None
                )
            )
    for part in ("fidelity_end", "fidelity_start", "fidelity_oracle", "fidelity_fit"):
        if part in out:
            print(f"{part}: " + ", ".join(f"{k} IoU {v['iou']:.3f}" for k, v in out[part].items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
