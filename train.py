"""Train the paper's method (or an experiment): ``python train.py [+experiment=NAME] [overrides]``.

GAN pre-training, then the actor-critic with the simulated robot (Algorithm 1), then the evaluation.
A run folder holds the resolved config, metrics, image grids, the checkpoint and eval.json;
``resume=<run folder>`` continues a killed or interrupted run (calligraphy/runfolder.py: its states,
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

from calligraphy.run import RunError, RunInterrupted, remove_unused, train


@hydra.main(config_path="conf", config_name="config", version_base="1.3")
def main(cfg: DictConfig) -> dict:
    hydra_cfg = HydraConfig.get()
    run_dir = Path(hydra_cfg.runtime.output_dir)
    try:
        summary = train(cfg, run_dir, overrides=list(hydra_cfg.overrides.task))
    except RunInterrupted as e:
        print(f"interrupted: {e}", file=sys.stderr)
        sys.exit(128 + e.signum)
    except RunError as e:
        print(f"error: {e}", file=sys.stderr)
        sys.exit(1)
    finally:
        remove_unused(run_dir)  # Hydra made it before main(): a refused start or a resume leaves none
    print(json.dumps(summary, indent=1))
    return summary


if __name__ == "__main__":
    main()
