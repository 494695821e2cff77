"""Typed configs: the schema of the ``algorithm``, ``model``, ``robot`` and ``data`` config groups.

Each group's base YAML (``conf/algorithm/paper.yaml``, ``conf/model/paper.yaml``,
``conf/robot/default.yaml``, ``conf/data/default.yaml``) starts from its schema here
(``defaults: [schema, _self_]``), as Hydra's "structured configs as schema" pattern does.  The YAML
holds the values and the comments that give their reading of the paper (one place for a default);
the schema holds the keys and their types, so Hydra refuses a misspelt key
(``algorithm.lrr=...``) or a value of the wrong type (``algorithm.batch_size=sixty``) when it
composes the config, before anything runs.  The robot's schema is the writer's own dataclass,
``envs.config.WriterConfig``: the keys the env takes are the keys the config may hold.

Sections that only some algorithms have (``pathwise``, ``chao``, ``fit``) are optional: null unless
that algorithm's YAML sets them, and typed when it does.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, List, Optional

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING

from calligraphy.config.export import ExportConfig
from calligraphy.config.fit import FitConfig
from envs.config import WriterConfig


@dataclass
class GANConfig:
    pretrain_iterations: int = MISSING
    d_steps: int = MISSING
    g_steps: int = MISSING
    lipschitz: str = MISSING
    penalty_weight: float = MISSING
    clip_value: float = MISSING
    mismatch_fraction: float = MISSING
    class_mismatch_fraction: float = MISSING


@dataclass
class ActorCriticConfig:
    max_iterations: int = MISSING
    state: str = MISSING
    reward: str = MISSING
    actor_every: int = MISSING
    critic_every: int = MISSING
    discriminator_every: int = MISSING
    discriminator_steps: int = MISSING
    mix_lambda: float = MISSING
    logits_penalty: float = MISSING
    invert_gradients: bool = MISSING
    critic_steps: int = MISSING


@dataclass
class ExplorationConfig:
    type: str = MISSING
    theta: float = MISSING
    sigma: float = MISSING
    dt: float = MISSING
    reset_every: int = MISSING
    shared: bool = MISSING


@dataclass
class StopConfig:
    tau_d: float = MISSING
    tau_s: float = MISSING
    lag: int = MISSING
    window: int = MISSING
    min_iterations: int = MISSING


@dataclass
class ReplayBufferConfig:
    enabled: bool = MISSING
    size: int = MISSING
    rescore: bool = MISSING


@dataclass
class PathwiseConfig:
    reward: str = MISSING
    d_steps: int = MISSING
    straight_through: bool = MISSING
    chamfer_weight: float = MISSING
    chamfer_until: float = MISSING
    augment: bool = MISSING
    self_written_fraction: float = MISSING
    discriminator_weight: float = MISSING


@dataclass
class ChaoConfig:
    bins: List[int] = MISSING
    baseline: str = MISSING
    entropy_coef: float = MISSING
    d_steps: int = MISSING


# TorchRL's own algorithms on the sub-action env (calligraphy/learners/stock.py)
STOCK_ALGORITHMS = ("ddpg", "td3", "sac", "ppo")


@dataclass
class SACSettings:
    alpha_init: float = MISSING
    target_entropy: Any = MISSING  # "auto" (minus the action's size) or a number


@dataclass
class TD3Settings:
    policy_noise: float = MISSING
    noise_clip: float = MISSING
    policy_delay: int = MISSING
    exploration_sigma: float = MISSING


@dataclass
class DDPGSettings:
    exploration_sigma: float = MISSING


@dataclass
class PPOSettings:
    clip_epsilon: float = MISSING
    epochs: int = MISSING
    gae_lambda: float = MISSING
    entropy_coeff: float = MISSING
    critic_coeff: float = MISSING


@dataclass
class OffPolicySettings:
    """What the off-policy algorithms (SAC, TD3, DDPG) share and PPO has none of: each null under algorithm=ppo
    (the keys stay, so that one given there is named by the check rather than lost in Hydra's merge)."""

    buffer_size: Optional[int] = MISSING
    init_random_frames: Optional[int] = MISSING
    updates_per_step: Optional[int] = MISSING
    tau: Optional[float] = MISSING


@dataclass
class StockConfig:
    """The settings TorchRL's algorithms share (conf/algorithm/sac.yaml) and each one's own section."""

    episodes_per_batch: int = MISSING
    sample_size: int = MISSING
    gamma: float = MISSING
    hidden: int = MISSING
    off_policy: OffPolicySettings = field(default_factory=OffPolicySettings)
    discriminator_steps: int = MISSING
    partial_strokes: str = MISSING
    sac: Optional[SACSettings] = None
    td3: Optional[TD3Settings] = None
    ddpg: Optional[DDPGSettings] = None
    ppo: Optional[PPOSettings] = None


@dataclass
class AlgorithmConfig:
    name: str = MISSING
    batch_size: int = MISSING
    lr: float = MISSING
    adam_betas: List[float] = MISSING
    actor_lr: Optional[float] = MISSING
    critic_lr: Optional[float] = MISSING
    generator_lr: Optional[float] = MISSING
    discriminator_lr: Optional[float] = MISSING
    gan: GANConfig = field(default_factory=GANConfig)
    cuda_graph: Any = MISSING  # auto, true or false
    actor_critic: ActorCriticConfig = field(default_factory=ActorCriticConfig)
    exploration: ExplorationConfig = field(default_factory=ExplorationConfig)
    stop: StopConfig = field(default_factory=StopConfig)
    replay_buffer: ReplayBufferConfig = field(default_factory=ReplayBufferConfig)
    pathwise: Optional[PathwiseConfig] = None  # algorithm=pathwise
    chao: Optional[ChaoConfig] = None  # algorithm=chao_gan
    fit: Optional[FitConfig] = None  # algorithm=supervised: the targets' fit (python -m calligraphy.fit's settings)
    stock: Optional[StockConfig] = None  # algorithm=ddpg|td3|sac|ppo: TorchRL's algorithms on the sub-action env


@dataclass
class ModelConfig:
    noise_dim: int = MISSING
    generator_channels: List[int] = MISSING
    discriminator_channels: List[int] = MISSING
    discriminator_hidden: int = MISSING
    actor_hidden: int = MISSING
    critic_hidden: int = MISSING
    critic_layers: int = MISSING
    critic_arch: str = MISSING
    leaky_slope: float = MISSING
    conditional: bool = MISSING
    embed_dim: int = MISSING
    actor_trains_trunk: bool = MISSING


# the crop frame's blank border round a stroke's ink, a fraction of the image side: data.margin's
# default (conf/data/default.yaml holds it for the config), and the code's wherever it crops unconfigured
CROP_MARGIN = 0.125


@dataclass
class DataConfig:
    classes: Any = MISSING  # a list of cnchar letters or Chinese names, or "all"
    max_per_class: Optional[int] = MISSING
    test_fraction: float = MISSING
    seed: int = MISSING
    resolution: int = MISSING
    normalisation: str = MISSING
    margin: float = CROP_MARGIN
    folder: Optional[str] = MISSING


@dataclass
class EnvConfig:
    """The env a stroke is written in (envs.CalligraphyEnv): K sub-actions, the reward and its timing."""

    sub_actions: int = MISSING
    reward: Optional[str] = MISSING
    timing: str = MISSING


SCHEMAS = {
    "algorithm": AlgorithmConfig,
    "model": ModelConfig,
    "robot": WriterConfig,
    "data": DataConfig,
    "env": EnvConfig,
}
WRITE_SCHEMAS = {"export": ExportConfig}  # write.py's groups (conf/write.yaml), not a run's


def register() -> None:
    """Store the schemas in Hydra's ConfigStore as ``<group>/schema`` (idempotent)."""
    cs = ConfigStore.instance()
    for group, node in {**SCHEMAS, **WRITE_SCHEMAS}.items():
        cs.store(group=group, name="schema", node=node)
