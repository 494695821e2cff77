"""One training run: the run folder, resume, logging, the Trainer, and the evaluation at the end."""

from __future__ import annotations

import time
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from .checkpoint import CHECKPOINT, CheckpointError, fingerprint, load_checkpoint, write_json_atomic
from .loggers import make_logger
from .methods import make_trainer
from .trainer import NonFiniteLossError, structure_of

CONFIG = "config.yaml"


class RunError(RuntimeError):
    """A run that cannot start or had to stop, with a message for the user."""


def resolve_resume(cfg: DictConfig) -> tuple[DictConfig, Path, dict]:
    """Validate a ``resume=<run folder>`` request before anything is written anywhere."""
    folder = Path(cfg.resume)
    if not folder.is_dir():
        raise RunError(f"resume: {folder} is not a run folder")
    if not (folder / CONFIG).is_file():
        raise RunError(f"resume: {folder} holds no {CONFIG}; is it a run folder of train.py?")
    saved = OmegaConf.load(folder / CONFIG)
    if cfg.device != "auto":
        saved.device = cfg.device  # the same run may continue on another device
    try:
        state = load_checkpoint(folder / CHECKPOINT, expect_fingerprint=fingerprint(structure_of(saved)))
    except CheckpointError as e:
        raise RunError(f"resume: {e}") from None
    return saved, folder, state


def train(cfg: DictConfig, run_dir: Path) -> dict:
    state = None
    if cfg.get("resume"):
        cfg, run_dir, state = resolve_resume(cfg)
    run_dir.mkdir(parents=True, exist_ok=True)
    resolved = OmegaConf.to_container(cfg, resolve=True)
    if state is None:
        (run_dir / CONFIG).write_text(OmegaConf.to_yaml(OmegaConf.create(resolved)))
    logger = make_logger(cfg.logger, run_dir, resolved, name=f"{cfg.experiment}-seed{cfg.seed}")
    try:
        trainer = make_trainer(cfg, run_dir, logger=logger)
        if state is not None:
            trainer.load_state_dict(state)
        start = time.perf_counter()
        try:
            summary = trainer.run(progress=cfg.run.progress)
        except NonFiniteLossError as e:
            raise RunError(str(e)) from None
        summary.update(run_dir=str(run_dir), device=str(trainer.device), resumed=state is not None)
        if cfg.eval.at_end:
            from .eval.run import evaluate_run

            metrics = evaluate_run(run_dir, trainer=trainer, inception=cfg.eval.inception)
            summary["eval"] = {k: metrics[k] for k in ("fidelity_iou", "fid_stroke") if k in metrics}
        summary["total_wall_s"] = round(time.perf_counter() - start, 2)
        write_json_atomic(run_dir / "summary.json", summary)
        return summary
    finally:
        if logger is not None and hasattr(logger, "finish"):
            logger.finish()

