"""Run loggers: torchrl's CSV (default), wandb (offline unless you are logged in) and TensorBoard.

torchrl's loggers take scalars; images go to PNG files in the run folder, and to wandb as
``wandb.Image`` when wandb is on.
"""

from __future__ import annotations

import os
from pathlib import Path

from torchrl.record.loggers import CSVLogger, TensorboardLogger, WandbLogger


def _wandb_logged_in() -> bool:
    if os.environ.get("WANDB_API_KEY"):
        return True
    netrc = Path.home() / ".netrc"
    return netrc.is_file() and "api.wandb.ai" in netrc.read_text(errors="ignore")


class _ImageMixin:
    def log_image(self, tag: str, path: Path) -> None:  # PNGs are already in the run folder
        pass


def make_logger(logger_cfg, run_dir: Path, config: dict, name: str):
    backend = logger_cfg.backend
    if backend == "none":
        return None
    if backend == "csv":

        class Logger(_ImageMixin, CSVLogger):
            pass

        return Logger(exp_name="logs", log_dir=str(run_dir))
    if backend == "tensorboard":

        class Logger(_ImageMixin, TensorboardLogger):
            pass

        return Logger(exp_name="logs", log_dir=str(run_dir))
    if backend == "wandb":
        import wandb  # noqa: PLC0415 (0.5 s on top of TorchRL; only the wandb logger needs it)

        mode = logger_cfg.mode
        if mode == "auto":
            mode = "online" if _wandb_logged_in() else "offline"
        if mode not in ("online", "offline", "disabled"):
            raise ValueError(f"unknown logger.mode {mode!r}; expected auto, online, offline or disabled")

        class Logger(WandbLogger):
            def log_image(self, tag: str, path: Path) -> None:
                self.experiment.log({f"images/{tag}": wandb.Image(str(path))})

            def finish(self) -> None:
                self.experiment.finish()

        return Logger(
            exp_name=name,
            offline=mode == "offline",
            save_dir=str(run_dir),
            project=logger_cfg.project,
            config=config,
            mode=mode,
            reinit="finish_previous",  # Hydra's basic launcher runs every job of a sweep in one process
            log_env_packages=False,
        )
    raise ValueError(f"unknown logger backend {backend!r}; expected csv, wandb, tensorboard or none")
