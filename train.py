"""Train the paper's method (or an experiment): ``python train.py [+experiment=NAME] [overrides]``.

GAN pre-training, then the actor-critic with the simulated robot (Algorithm 1), then the evaluation.
A run folder holds the resolved config, metrics, image grids, the checkpoint and eval.json;
``resume=<run folder>`` continues a killed run.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from calligraphy.run import RunError, train


@hydra.main(config_path="conf", config_name="config", version_base="1.3")
def main(cfg: DictConfig) -> dict:
    run_dir = Path(HydraConfig.get().runtime.output_dir)
    try:
        summary = train(cfg, run_dir)
    except RunError as e:
        print(f"error: {e}", file=sys.stderr)
        sys.exit(1)
    print(json.dumps(summary, indent=1))
    return summary


if __name__ == "__main__":
    main()
