"""Write a given stroke with a trained run: ``python write.py checkpoint=<run folder> image=<png> [stroke=j]``,
or with waypoints fitted to the image itself: ``python write.py method=fit image=<png>`` (no checkpoint).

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
    needs = ("checkpoint", "image") if cfg.method == "policy" else ("image",)
    missing = [k for k in needs if OmegaConf.is_missing(cfg, k)]
    if missing:
        usage = "python write.py checkpoint=<run folder> image=<png>, or method=fit image=<png>"
        print(f"error: give {' and '.join(f'{k}=...' for k in missing)} ({usage})", file=sys.stderr)
        sys.exit(1)
    try:
        result = write_stroke(
            None if OmegaConf.is_missing(cfg, "checkpoint") else cfg.checkpoint,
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
            method=cfg.method,
        )
    except WriteError as e:
        print(f"error: {e}", file=sys.stderr)
        sys.exit(1)
    print(json.dumps(result, indent=1, ensure_ascii=False))
    return result


if __name__ == "__main__":
    main()
