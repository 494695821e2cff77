"""A trained policy as an artefact: the actor and what using it needs, loaded without training's state.

Every checkpoint of a run writes ``policy.pt`` beside ``checkpoint.pt``: the actor's weights, the
run's resolved config (robot, data preprocessing, model), its stroke classes, the checkpoint's
fingerprint and iteration counts.  ``load_run_policy(run)`` rebuilds the actor alone from it (no data set,
no generator, discriminator, critic, optimisers, replay buffer or env), so ``write.py``, the character
writer, the evaluation of characters and a real arm's controller start in well under a second.  A
run folder from before ``policy.pt`` existed is read through its checkpoint instead (slower, same result).
"""

from __future__ import annotations

from pathlib import Path

import torch
from omegaconf import OmegaConf

from calligraphy.config.run_config import load_config
from calligraphy.config.schema import STOCK_ALGORITHMS
from calligraphy.config.structure import structure_of
from calligraphy.config.values import make_device, make_writer_config
from calligraphy.core.checkpoint import CHECKPOINT, CheckpointError, fingerprint, load_checkpoint, save_atomic
from calligraphy.core.run_files import CONFIG, POLICY, RunFolderError, check_run_folder
from calligraphy.core.safe_load import LoadError, load_tensors
from calligraphy.data.records import resolve_classes
from calligraphy.nets.build import make_chao_networks, make_networks, make_stock_networks
from envs import RobotWriter


def make_actor(cfg, n_classes: int, paired: bool) -> torch.nn.Module:
    """The actor network of a run's config (weights untrained), as its trainer builds it."""
    if cfg.algorithm.name == "chao_gan":
        return make_chao_networks(
            cfg.model, cfg.algorithm.chao, n_classes, cfg.robot.n_waypoints, cfg.robot.resolution
        )["actor"]
    if cfg.algorithm.name in STOCK_ALGORITHMS:  # a sub-action policy, writing its K steps with the run's robot
        return make_stock_networks(cfg, n_classes, RobotWriter(make_writer_config(cfg.robot)))["actor"]
    action_dim = 3 * int(cfg.robot.n_waypoints)
    return make_networks(cfg.model, n_classes, action_dim, cfg.robot.resolution, paired=paired)["actor"]


class Policy:
    """Stroke images (N, 1, H, W) and class labels -> actions (N, 3 * n_waypoints) in [0, 1]."""

    def __init__(self, actor: torch.nn.Module, cfg, classes, fingerprint: str, iterations: dict, device="cpu"):
        self.device = torch.device(device)
        self.actor = actor.to(self.device).eval()
        self.cfg, self.classes, self.fingerprint = cfg, tuple(classes), fingerprint
        self.gan_iteration, self.ac_iteration = int(iterations["gan"]), int(iterations["actor_critic"])

    @torch.no_grad()
    def __call__(self, images: torch.Tensor, labels: torch.Tensor) -> torch.Tensor:
        return self.actor(images.to(self.device), labels.to(self.device))

    @property
    def conditional(self) -> bool:
        return bool(self.cfg.model.conditional)

    # ---- the artefact --------------------------------------------------------------------------------
    @staticmethod
    def state_of(trainer, iterations: dict) -> dict:
        """What ``policy.pt`` holds for ``trainer``'s current actor, trained ``iterations`` ({"gan": n, "actor_critic": m})."""
        return {
            "config": OmegaConf.to_container(trainer.cfg, resolve=True),
            "classes": list(trainer.train_ds.classes),
            "paired": bool(trainer.paired),
            "actor": {k: v.detach().cpu() for k, v in trainer.nets["actor"].state_dict().items()},
            "fingerprint": trainer.fingerprint,
            "iterations": dict(iterations),
        }

    @classmethod
    def save(cls, trainer, path: Path, iterations: dict) -> Path:
        return save_atomic(cls.state_of(trainer, iterations), Path(path))

    @classmethod
    def from_state(cls, state: dict, device="cpu") -> "Policy":
        cfg = OmegaConf.create(state["config"])
        actor = make_actor(cfg, len(state["classes"]), state["paired"])
        actor.load_state_dict(state["actor"])
        return cls(actor, cfg, state["classes"], state["fingerprint"], state["iterations"], device)


def load_run_policy(folder, device: str = "cpu") -> Policy:
    """The policy of a run folder (or its checkpoint.pt); a RunFolderError naming anything wrong."""
    folder = check_run_folder(folder, need=(CONFIG, CHECKPOINT))
    try:
        device = make_device(str(device))
    except (ValueError, RuntimeError) as e:
        raise RunFolderError(f"device: {e}") from None
    if not (folder / POLICY).exists():  # a run folder written before policy.pt
        return Policy.from_state(policy_state_of_checkpoint(folder), device)
    try:
        state = load_tensors(folder / POLICY, what="policy")
    except LoadError as e:
        raise RunFolderError(str(e)) from None
    try:
        return Policy.from_state(state, device)
    except (KeyError, RuntimeError, ValueError, TypeError) as e:
        raise RunFolderError(
            f"{folder / POLICY} is incomplete or from another version ({type(e).__name__}: {e})"
        ) from None


def policy_state_of_checkpoint(folder: Path) -> dict:
    """What ``policy.pt`` would hold, read off a checkpoint written before policy.pt existed: the
    actor's weights, the config, the classes (the data set's, resolved from the config) and the counts."""
    try:
        cfg = load_config(folder)
        ckpt = load_checkpoint(folder / CHECKPOINT, expect_fingerprint=fingerprint(structure_of(cfg)))
        if cfg.data.get("folder"):
            raise RunFolderError(
                f"{folder} holds no {POLICY} and trained on a folder of images, whose classes only "
                f"the folder knows: resume it once (resume={folder}) to write {POLICY}"
            )
        return {
            "config": OmegaConf.to_container(cfg, resolve=True),
            "classes": list(resolve_classes(cfg.data.classes)),
            "paired": cfg.algorithm.actor_critic.reward == "paired_discriminator",
            "actor": ckpt["models"]["actor"],
            "fingerprint": ckpt["fingerprint"],
            "iterations": {"gan": ckpt["gan_iteration"], "actor_critic": ckpt["ac_iteration"]},
        }
    except CheckpointError as e:
        raise RunFolderError(str(e)) from None
    except (KeyError, TypeError, ValueError) as e:
        raise RunFolderError(
            f"{folder / CHECKPOINT} is incomplete or from another version ({type(e).__name__}: {e})"
        ) from None
