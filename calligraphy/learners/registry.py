"""Which trainer runs a config: ``algorithm.name`` -> the class that implements that method."""

from __future__ import annotations

from calligraphy.learners.chao import ChaoGANTrainer
from calligraphy.learners.paper import Trainer
from calligraphy.learners.pathwise import PathwiseTrainer, SupervisedTrainer

TRAINERS = {"paper": Trainer, "chao_gan": ChaoGANTrainer, "pathwise": PathwiseTrainer, "supervised": SupervisedTrainer}


def make_trainer(cfg) -> Trainer:
    name = cfg.algorithm.name
    if name not in TRAINERS:
        raise ValueError(f"unknown algorithm.name {name!r}; expected one of {sorted(TRAINERS)}")
    return TRAINERS[name](cfg)
