"""Write a given stroke with a trained run: ``python write.py checkpoint=<run folder> image=<png> [stroke=j]``.

Preprocesses the image as a user data folder's images are, runs the run's actor, and writes
``waypoints.json``, ``joints.csv`` (joint angles at ``control_rate_hz``) and ``preview.png`` into
``out`` (default ``<image folder>/<image stem>_write/``); settings and the time law: conf/write.yaml.
A Hydra entry point like train.py, so the same ``key=value`` overrides work and conf/write.yaml
documents every default (the price: a Chinese class name must be quoted, ``'stroke="横"'``).  Any input it cannot use: ``error: ...`` on stderr, exit code 1, nothing
written.  From Python: ``calligraphy.write.write_stroke``.
"""

from __future__ import annotations

import json
import sys

import hydra
from omegaconf import DictConfig, OmegaConf

from calligraphy.write import WriteError, write_stroke


@hydra.main(config_path="conf", config_name="write", version_base="1.3")
def main(cfg: DictConfig) -> dict:
    missing = [k for k in ("checkpoint", "image") if OmegaConf.is_missing(cfg, k)]
    if missing:
        print(f"error: give {' and '.join(f'{k}=...' for k in missing)} (python write.py checkpoint=<run folder> image=<png>)", file=sys.stderr)
        sys.exit(1)
    try:
        result = write_stroke(
            cfg.checkpoint,
            cfg.image,
            stroke=cfg.stroke,
            out_dir=cfg.out,
            control_rate_hz=cfg.control_rate_hz,
            speed_m_s=cfg.speed_m_s,
            duration_s=cfg.duration_s,
            profile=cfg.profile,
            device=cfg.device,
            invert=cfg.invert,
            seed=cfg.seed,
        )
    except WriteError as e:
        print(f"error: {e}", file=sys.stderr)
        sys.exit(1)
    if result["warning"]:
        print(f"warning: {result['warning']}: written with the actor as it was then", file=sys.stderr)
    print(json.dumps(result, indent=1, ensure_ascii=False))
    return result


if __name__ == "__main__":
    main()
