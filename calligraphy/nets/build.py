"""The networks of a run's config (weights untrained): the paper's four, or Chao et al.'s two; the device.

Apart from ``calligraphy.learn.factory`` so that building a network needs torch and the model classes
alone: ``calligraphy.nets.policy`` rebuilds a trained actor with nothing of training imported.
"""

from __future__ import annotations

import torch

from calligraphy.config.values import plain
from calligraphy.nets.models import Actor, CategoricalWaypointPolicy, Critic, Discriminator, Generator, StructuredCritic
from calligraphy.nets.subaction import StrokeActor, SubActionEncoder, SubActionPolicy, SubActionValue


def _common(m: dict, n_classes: int) -> dict:
    return {"n_classes": n_classes if m["conditional"] else 0, "embed_dim": m["embed_dim"], "slope": m["leaky_slope"]}


def make_networks(
    model_cfg, n_classes: int, action_dim: int, resolution: int, paired: bool = False
) -> dict[str, torch.nn.Module]:
    m = plain(model_cfg)
    common = _common(m, n_classes)
    generator = Generator(m["noise_dim"], tuple(m["generator_channels"]), resolution=resolution, **common)
    discriminator = Discriminator(
        tuple(m["discriminator_channels"]), m["discriminator_hidden"], resolution=resolution, paired=paired, **common
    )
    actor = Actor(discriminator.trunk, action_dim, m["actor_hidden"], train_trunk=m["actor_trains_trunk"], **common)
    arch = m["critic_arch"]
    if arch == "mlp":  # the paper's five FC layers on (image, action)
        critic = Critic(resolution * resolution, action_dim, m["critic_hidden"], layers=m["critic_layers"], **common)
    elif arch in ("conv", "action_embedding"):
        critic = StructuredCritic(
            resolution,
            action_dim,
            m["critic_hidden"],
            layers=m["critic_layers"],
            image="conv" if arch == "conv" else "flat",
            channels=tuple(m["discriminator_channels"]),
            **common,
        )
    else:
        raise ValueError(f"unknown model.critic_arch {arch!r}; expected mlp, action_embedding or conv")
    return {"generator": generator, "discriminator": discriminator, "actor": actor, "critic": critic}


def make_chao_networks(
    model_cfg, chao_cfg, n_classes: int, n_waypoints: int, resolution: int
) -> dict[str, torch.nn.Module]:
    """Chao et al.'s baseline: a WGAN discriminator (real vs written) and the categorical policy."""
    m, c = plain(model_cfg), plain(chao_cfg)
    common = _common(m, n_classes)
    discriminator = Discriminator(
        tuple(m["discriminator_channels"]), m["discriminator_hidden"], resolution=resolution, **common
    )
    policy = CategoricalWaypointPolicy(
        resolution, n_waypoints, tuple(c["bins"]), tuple(m["discriminator_channels"]), m["actor_hidden"], **common
    )
    return {"discriminator": discriminator, "actor": policy}


def make_stock_networks(cfg, n_classes: int, writer) -> dict[str, torch.nn.Module]:
    """TorchRL's algorithms on the sub-action env (``algorithm=ddpg|td3|sac|ppo``): the policy, its critic (a
    Q-value, or PPO's state value), each on an encoder of its own, and the policy as the project's actor
    (``StrokeActor``: the whole stroke's waypoints, written in ``env.sub_actions`` steps by ``writer``)."""
    m, k, n = plain(cfg.model), int(cfg.env.sub_actions), int(cfg.robot.n_waypoints)
    hidden, action_dim = int(cfg.algorithm.stock.hidden), 3 * n // k
    common = _common(m, n_classes)

    def encoder():
        channels = tuple(m["discriminator_channels"])
        return SubActionEncoder(cfg.robot.resolution, k, n, channels=channels, hidden=hidden, **common)

    name = cfg.algorithm.name
    policy = SubActionPolicy(encoder(), action_dim, stochastic=name in ("sac", "ppo"))
    nets = {"policy": policy, "actor": StrokeActor(policy, writer, k)}
    if name == "ppo":
        nets["value"] = SubActionValue(encoder(), 0, hidden, common["slope"])
    else:
        nets["qvalue"] = SubActionValue(encoder(), action_dim, hidden, common["slope"])
    return nets
