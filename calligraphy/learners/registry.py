"""Which trainer runs a config: ``algorithm.name`` -> the class that implements that method."""

from __future__ import annotations

from calligraphy.learners.chao import ChaoGANTrainer
from calligraphy.learners.paper import Trainer
from calligraphy.learners.pathwise import PathwiseTrainer, SupervisedTrainer
from calligraphy.learners.stock import StockTrainer

TRAINERS = {
    "paper": Trainer,
    "chao_gan": ChaoGANTrainer,
    "pathwise": PathwiseTrainer,
    "supervised": SupervisedTrainer,
    # TorchRL's own algorithms on the sub-action env
    **dict.fromkeys(("ddpg", "td3", "sac", "ppo"), StockTrainer),
}


def make_trainer(cfg) -> Trainer:
    name = cfg.algorithm.name
    if name not in TRAINERS:
        raise ValueError(f"unknown algorithm.name {name!r}; expected one of {sorted(TRAINERS)}")
    return TRAINERS[name](cfg)
