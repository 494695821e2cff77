"""Where a stroke's waypoints come from: a trained run's policy (``policy_source``; the run read by
``load_run``, the class by ``class_label``) or the per-image fitter (``fit_source``).  Either gives
(actions, the robot that writes them, the preprocessed target, whether its ink was dark, the class
label and letter, the record of where they came from, the data normalisation the target is in)."""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path

import torch

from calligraphy.config.schema import CROP_MARGIN
from calligraphy.config.values import make_device, make_writer_config
from calligraphy.core.checkpoint import CHECKPOINT
from calligraphy.core.run_files import CONFIG, RunFolderError, check_run_folder
from calligraphy.core.run_status import state_of, status_note
from calligraphy.data import STROKE_TYPES, resolve_classes
from calligraphy.fit import FitConfig, fit_strokes
from calligraphy.nets.policy import load_run_policy
from calligraphy.nets.pretrained import load_pretrained, read_card
from calligraphy.nets.writers import writer_folder
from calligraphy.writing.character import CharacterError
from calligraphy.writing.errors import WriteError
from calligraphy.writing.image_input import preprocess_stroke
from calligraphy.writing.limits import DEFAULT_LIMITS, WriteLimits, check_count, check_writer
from calligraphy.writing.stroke_methods import runless_writer
from envs import WriterConfig
from envs.writer import check_action


def load_run(writer: str | Path, device: str = "cpu", limits: WriteLimits = DEFAULT_LIMITS):
    """A writer (a shipped writer's name, a save_pretrained folder, a run folder or its checkpoint.pt)
    -> (its Policy, the record of where it came from), every failure as a WriteError naming it; its
    robot (from a config anyone may have edited) within ``limits``."""
    try:
        folder, pretrained = writer_folder(writer)
        if pretrained:
            policy, record = _pretrained(writer, folder, device)
        else:
            folder = check_run_folder(folder, need=(CONFIG, CHECKPOINT))
            policy = load_run_policy(folder, device)
            record = {
                "run_dir": str(folder.resolve()),
                **_trained(policy),
                "state": state_of(folder),  # finished, or how far from it (calligraphy/run/folder.py)
                "warning": status_note(folder),  # None for a finished run
            }
    except RunFolderError as e:
        raise WriteError(f"checkpoint: {e}") from None
    check_writer(make_writer_config(policy.cfg.robot), limits, f"checkpoint {writer}")
    return policy, record


def _pretrained(writer, folder: Path, device: str):
    policy = load_pretrained(folder, device)
    card = read_card(folder)
    record = {"writer": str(writer), "writer_dir": str(folder.resolve()), **_trained(policy)}
    record["card"] = {k: card.get(k) for k in ("commit", "command", "fidelity_iou")}
    return policy, record


def _trained(policy) -> dict:
    cfg = policy.cfg
    return {
        "fingerprint": policy.fingerprint,
        "experiment": cfg.experiment,
        "method": cfg.algorithm.name,
        "seed": cfg.seed,
        "classes": list(policy.classes),
        "normalisation": cfg.data.normalisation,
        "gan_iterations": policy.gan_iteration,
        "ac_iterations": policy.ac_iteration,
    }


def class_label(policy, stroke) -> tuple[int, str | None]:
    """The label index the policy wants and the class letter (None for an unconditional model)."""
    letters = policy.classes
    listing = ", ".join(f"{c} ({STROKE_TYPES[c].name})" for c in letters)
    conditional = policy.conditional
    if stroke is None:
        if len(letters) == 1:
            return 0, letters[0]
        if conditional:
            raise WriteError(
                f"this model writes {len(letters)} stroke classes: say which with stroke=<class>, one of {listing}"
            )
        return 0, None  # the networks ignore the label
    try:
        (letter,) = resolve_classes([str(stroke)])
    except ValueError:
        raise WriteError(f"unknown stroke class {stroke!r}; this model writes {listing}") from None
    if letter not in letters:
        raise WriteError(
            f"stroke class {stroke!r} ({letter}) is not one this model was trained on; it writes {listing}"
        )
    return letters.index(letter), letter


def policy_source(run_dir, gray, image_path, stroke, invert, device, limits: WriteLimits = DEFAULT_LIMITS):
    """The run's trained actor: its robot, its data preprocessing, its class label."""
    policy, record = load_run(run_dir, device, limits)
    cfg = policy.cfg
    writer_cfg = make_writer_config(cfg.robot)
    target, ink_dark = preprocess_stroke(
        gray, cfg.data.normalisation, cfg.data.margin, writer_cfg.resolution, invert, where=f"image {image_path}"
    )
    label, letter = class_label(policy, stroke)
    actions = policy(torch.from_numpy(target)[None, None], torch.tensor([label])).float()
    try:
        check_action(actions, writer_cfg.n_waypoints)
    except ValueError as e:
        raise WriteError(
            f"checkpoint: the policy of {run_dir} does not give {writer_cfg.n_waypoints} waypoints in [0, 1]: {e}"
        ) from None
    return actions, writer_cfg, target, ink_dark, label, letter, record, cfg.data.normalisation


def runless_robot(waypoints: int | None, limits: WriteLimits = DEFAULT_LIMITS) -> WriterConfig:
    """The default robot writing ``waypoints`` a stroke (``runless_writer``) for a write without a run, the
    number checked against ``limits``: a bad one is a WriteError."""
    try:
        writer = runless_writer(waypoints)
    except CharacterError as e:
        raise WriteError(str(e)) from None
    check_count("waypoints", writer.n_waypoints, "max_waypoints", limits)
    return writer


def fit_source(
    run_dir, gray, image_path, stroke, invert, device, fit_config=None, waypoints=None, limits=DEFAULT_LIMITS
):
    """Waypoints fitted to the image itself (no run): the default robot writing ``waypoints`` a stroke
    (``runless_writer``) and the data's preprocessing."""
    if run_dir is not None:
        raise WriteError("method=fit uses no checkpoint: leave checkpoint= out (or use method=policy)")
    try:
        dev = make_device(device)
    except (ValueError, RuntimeError) as e:
        raise WriteError(f"device: {e}") from None
    writer_cfg = runless_robot(waypoints, limits)
    target, ink_dark = preprocess_stroke(
        gray, "crop", CROP_MARGIN, writer_cfg.resolution, invert, where=f"image {image_path}"
    )
    letter = None
    if stroke is not None:
        try:
            (letter,) = resolve_classes([str(stroke)])
        except ValueError:
            raise WriteError(
                f"unknown stroke class {stroke!r}; expected one of cnchar's letters or names ({', '.join(STROKE_TYPES)})"
            ) from None
    fit_config = fit_config or FitConfig()
    fitted = fit_strokes(torch.from_numpy(target)[None, None], writer_cfg, fit_config, dev)
    record = {
        "fit": {
            "iou": round(float(fitted.iou[0]), 4),
            "start_iou": round(float(fitted.start_iou[0]), 4),
            **asdict(fit_config),
        }
    }
    return fitted.actions.to(dev), writer_cfg, target, ink_dark, None, letter, record, "crop"
