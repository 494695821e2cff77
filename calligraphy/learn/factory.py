"""``make_*`` factories: Hydra config -> the parts of a run (data, robot, env, networks, losses).

Each takes the resolved config (a DictConfig or plain dict) and builds one thing, so train.py, the
evaluation tools and write-a-stroke all assemble runs the same way.
"""

from __future__ import annotations

import torch
from tensordict.nn import TensorDictModule

from calligraphy.config.values import make_device, make_writer_config, plain  # noqa: F401 (the factories' names)
from calligraphy.learn.replay import ReplayRing
from calligraphy.nets.models import ActorWithLogits, PairedGenerator
from envs import CalligraphyEnv, RobotWriter
from envs.env import StrokeSource
from losses import DeterministicPolicyGradientLoss, RewardRegressionLoss, WGANDiscriminatorLoss, WGANGeneratorLoss


def make_env(cfg, dataset, device: torch.device, batch_size: int, seed: int) -> CalligraphyEnv:
    source = StrokeSource(dataset.images, dataset.labels, tuple(dataset.class_names))  # a user's folder or the data set
    reward = cfg.algorithm.actor_critic.reward
    if reward not in REWARDS:
        raise ValueError(f"unknown algorithm.actor_critic.reward {reward!r}; expected one of {sorted(REWARDS)}")
    # the env computes image rewards itself; a discriminator's score is the learner's (it changes in training)
    env_reward = reward if reward in ("cosine", "iou") else "cosine"
    writer = RobotWriter(make_writer_config(cfg.robot), seed=seed)
    return CalligraphyEnv(
        batch_size=batch_size, device=device, writer=writer, source=source, seed=seed, reward=env_reward
    )


REWARDS = ("cosine", "discriminator", "iou", "paired_discriminator")


def as_modules(nets: dict, paired: bool = False) -> dict[str, TensorDictModule]:
    """TensorDict views of the networks, with the keys the losses and the env use (the critic's where
    ``nets`` has one)."""
    generator = PairedGenerator(nets["generator"]) if paired else nets["generator"]
    modules = {
        "generator": TensorDictModule(generator, in_keys=["noise", "label"], out_keys=["generated"]),
        "discriminator": TensorDictModule(nets["discriminator"], in_keys=["image", "label"], out_keys=["score"]),
        "actor": TensorDictModule(
            ActorWithLogits(nets["actor"]), in_keys=["observation", "label"], out_keys=["action", "action_logits"]
        ),
    }
    if "critic" in nets:
        modules["critic"] = TensorDictModule(
            nets["critic"], in_keys=["observation", "action", "label"], out_keys=["state_action_value"]
        )
    return modules


def lipschitz_settings(algo_cfg) -> dict:
    """The WGAN discriminator's Lipschitz constraint, as WGANDiscriminatorLoss takes it."""
    gan = plain(algo_cfg)["gan"]
    return {"lipschitz": gan["lipschitz"], "penalty_weight": gan["penalty_weight"], "clip_value": gan["clip_value"]}


def make_adam(algo_cfg, params, name: str, capturable: bool = False) -> torch.optim.Adam:
    """Adam for network ``name``: ``algorithm.<name>_lr`` when set, else ``algorithm.lr`` (Table 1).
    ``capturable``: its step may run inside a CUDA graph (its step count lives on the device).

    On a GPU the step is torch's fused kernel (one launch for all of a network's tensors instead of a
    dozen per-op launches; the same update up to float rounding); on the CPU it is the default
    implementation, so CPU runs keep their numbers."""
    a = plain(algo_cfg)
    params = list(params)
    fused = bool(params) and all(p.is_cuda for p in params)
    return torch.optim.Adam(
        params, lr=a[f"{name}_lr"] or a["lr"], betas=tuple(a["adam_betas"]), capturable=capturable, fused=fused or None
    )


IMPLEMENTATION = ("capturable", "fused", "foreach", "differentiable")  # how a step runs, not what it computes


def load_optimizer(opt: torch.optim.Optimizer, state: dict) -> None:
    """``opt.load_state_dict(state)`` that keeps ``opt``'s own implementation (capturable, fused): a
    checkpoint written on another device or uncaptured must not switch a CUDA-graph step off, or on."""
    own = [{k: g[k] for k in IMPLEMENTATION if k in g} for g in opt.param_groups]
    opt.load_state_dict(state)
    for group, impl in zip(opt.param_groups, own):
        group.update(impl)
        if group.get("capturable") or group.get("fused"):  # these steps keep their step count on the device
            for p in group["params"]:
                st = opt.state.get(p, {})
                if torch.is_tensor(st.get("step")):
                    st["step"] = st["step"].to(device=p.device, dtype=torch.float32)


def make_losses(algo_cfg, modules: dict) -> dict:
    """The GAN's losses (Eq. 3, 4, 7) and, where ``modules`` has a critic, the actor-critic's (Eq. 5, 6)."""
    a = plain(algo_cfg)
    lipschitz = lipschitz_settings(a)
    losses = {
        "discriminator": WGANDiscriminatorLoss(modules["discriminator"], **lipschitz),
        "discriminator_mixed": WGANDiscriminatorLoss(
            modules["discriminator"], mix_lambda=a["actor_critic"]["mix_lambda"], **lipschitz
        ),
        "generator": WGANGeneratorLoss(modules["generator"], modules["discriminator"]),
    }
    if "critic" in modules:
        losses["critic"] = RewardRegressionLoss(modules["critic"])
        losses["actor"] = DeterministicPolicyGradientLoss(
            modules["actor"],
            modules["critic"],
            logits_penalty=a["actor_critic"]["logits_penalty"],
            invert_gradients=a["actor_critic"]["invert_gradients"],
        )
    return losses


def make_replay_buffer(algo_cfg, device: torch.device):
    """The critic's replay buffer (the paper names none: off by default)."""
    rb = plain(algo_cfg)["replay_buffer"]
    if not rb["enabled"]:
        return None

    keys = ["observation", "label", "action", ("next", "reward")] + ([("next", "written")] if rb["rescore"] else [])
    return ReplayRing(int(rb["size"]), keys, device)


def make_optimizers(
    algo_cfg, nets: dict, capturable: bool = False, gan_capturable: bool = False
) -> dict[str, torch.optim.Optimizer]:
    """``capturable``: the actor's and the critic's steps run inside the CUDA-graph iteration;
    ``gan_capturable``: the generator's and the discriminator's, inside the GAN iteration's graph.
    The critic's where ``nets`` has one."""
    actor = nets["actor"]
    # the actor's own layers; the shared convolutions belong to the discriminator's optimiser
    actor_params = [p for n, p in actor.named_parameters() if not n.startswith("trunk.")]
    if actor.train_trunk:
        actor_params += list(actor.trunk.parameters())
    opts = {
        "generator": make_adam(algo_cfg, nets["generator"].parameters(), "generator", gan_capturable),
        "discriminator": make_adam(algo_cfg, nets["discriminator"].parameters(), "discriminator", gan_capturable),
        "actor": make_adam(algo_cfg, actor_params, "actor", capturable),
    }
    if "critic" in nets:
        opts["critic"] = make_adam(algo_cfg, nets["critic"].parameters(), "critic", capturable)
    return opts
