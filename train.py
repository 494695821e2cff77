"""Train the paper's method (or an experiment): ``python train.py [+experiment=NAME] [overrides]``.

GAN pre-training, then the actor-critic with the simulated robot (Algorithm 1), then the evaluation.
A run folder holds the resolved config, metrics, image grids, the checkpoint and eval.json;
``resume=<run folder>`` continues a killed or interrupted run (calligraphy/run/folder.py: its states,
lock, overwrite and resume rules).  A bad input: ``error: ...`` on stderr, exit 1, no run folder left.
SIGINT/SIGTERM: the checkpoint is saved at the next iteration boundary, exit 128 + the signal.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from calligraphy.config.check import ConfigError, check_config
from calligraphy.core.run_files import RunFolderError, remove_if_empty
from calligraphy.core.run_status import refuse_if_in_use


@hydra.main(config_path="conf", config_name="config", version_base="1.3")
def main(cfg: DictConfig) -> dict:
    hydra_cfg = HydraConfig.get()
    run_dir = Path(hydra_cfg.runtime.output_dir)
    made = run_dir.is_dir() and not any(run_dir.iterdir())  # Hydra made it for this job, before main()
    try:
        # a busy folder or a bad value is refused at once, before torch is imported
        refuse_if_in_use(Path(str(cfg.resume)) if cfg.resume else run_dir)
        if cfg.resume is None:
            check_config(cfg)
        # torch, TorchRL, Warp: 5.8 s; the checks above answer in 0.5 s
        from calligraphy.run.training import RunError, RunInterrupted, train  # noqa: PLC0415

        try:
            summary = train(cfg, run_dir, overrides=list(hydra_cfg.overrides.task))
        except RunInterrupted as e:
            print(f"interrupted: {e}", file=sys.stderr)
            sys.exit(128 + e.signum)
        except RunError as e:
            print(f"error: {e}", file=sys.stderr)
            sys.exit(1)
    except (RunFolderError, ConfigError) as e:
        print(f"error: {e}", file=sys.stderr)
        sys.exit(1)
    finally:
        if made:  # a refused start, or a resume (it trains in its own folder), leaves no empty folder
            remove_if_empty(run_dir)
    print(json.dumps(summary, indent=1))
    return summary


if __name__ == "__main__":
    try:
        main()
    except KeyboardInterrupt:  # Ctrl-C before the run started (its own handler saves a started one)
        print("interrupted: before the run started; nothing was trained", file=sys.stderr)
        sys.exit(130)
