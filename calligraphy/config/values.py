"""Configs as values: a Hydra config as plain data, the device it names, the robot it describes."""

from __future__ import annotations

import torch
from omegaconf import DictConfig, OmegaConf

from envs import WriterConfig


def plain(cfg) -> dict:
    return OmegaConf.to_container(cfg, resolve=True) if isinstance(cfg, DictConfig) else dict(cfg)


def make_device(name: str) -> torch.device:
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    device = torch.device(name)
    if device.type == "cuda" and not torch.cuda.is_available():
        raise ValueError("device=cuda asked for, but torch sees no CUDA device (use device=cpu or device=auto)")
    return device


def make_writer_config(robot_cfg) -> WriterConfig:
    return WriterConfig.from_dict(plain(robot_cfg))
