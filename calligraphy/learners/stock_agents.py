"""TorchRL's stock algorithms on the sub-action env: the actor and critic modules, the loss (torchrl.objectives),
the exploration policy the collector runs, the target updater and the optimisers, as TorchRL's
sota-implementations build them (``make_sac_agent``, ``make_td3_agent``, ...), one function each.

Every loss is TorchRL's own; the networks (calligraphy/nets/subaction.py) read the env's observation.
``Agent.groups`` names, for each optimiser, the loss terms that train it: each term's gradient reaches
its own network alone (TorchRL detaches the others' parameters inside the loss; tests/test_stock.py).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import torch
from tensordict.nn import TensorDictModule, TensorDictSequential
from torchrl.modules import AdditiveGaussianModule, ProbabilisticActor, TanhNormal
from torchrl.objectives import ClipPPOLoss, DDPGLoss, LossModule, SACLoss, SoftUpdate, TD3Loss
from torchrl.objectives.value import GAE

from calligraphy.config.values import plain
from calligraphy.nets.subaction import OBSERVATION_KEYS, SubActionPolicy, SubActionValue


@dataclass
class Agent:
    loss: LossModule
    explore: torch.nn.Module  # what the collector runs
    groups: dict[str, tuple[list, tuple[str, ...]]]  # optimiser name -> (its parameters, the loss terms it steps on)
    updater: SoftUpdate | None = None  # the target networks' soft update (off-policy algorithms)
    advantage: torch.nn.Module | None = None  # PPO's GAE
    on_policy: bool = False
    delays: dict[str, int] = field(default_factory=dict)  # optimiser name -> step it every n-th update (TD3's actor)


def _params(module_params) -> list:
    return list(module_params.flatten_keys().values())


def stochastic_actor(policy: SubActionPolicy, action_spec, log_prob: bool = False) -> ProbabilisticActor:
    """A TanhNormal over [0, 1] (the env's action box) from the policy's (loc, scale)."""
    module = TensorDictModule(policy, in_keys=OBSERVATION_KEYS, out_keys=["loc", "scale"])
    return ProbabilisticActor(
        module,
        in_keys=["loc", "scale"],
        spec=action_spec,
        distribution_class=TanhNormal,
        distribution_kwargs={"low": 0.0, "high": 1.0},
        return_log_prob=log_prob,
    )


def qvalue_module(qvalue: SubActionValue) -> TensorDictModule:
    return TensorDictModule(qvalue, in_keys=[*OBSERVATION_KEYS, "action"], out_keys=["state_action_value"])


def gaussian_exploration(actor: TensorDictModule, action_spec, sigma: float, steps: int, device):
    """The actor plus N(0, sigma^2) noise, kept in the action box (TorchRL's AdditiveGaussianModule, no annealing)."""
    noise = AdditiveGaussianModule(
        spec=action_spec, sigma_init=sigma, sigma_end=sigma, annealing_num_steps=max(steps, 1), safe=True, device=device
    )
    return TensorDictSequential(actor, noise)


def make_sac(nets: dict, action_spec, s: dict, device) -> Agent:
    sac = s["sac"]
    actor = stochastic_actor(nets["policy"], action_spec)
    target = sac["target_entropy"]
    loss = SACLoss(
        actor,
        qvalue_module(nets["qvalue"]),
        num_qvalue_nets=2,
        loss_function="l2",
        alpha_init=float(sac["alpha_init"]),
        action_spec=action_spec,
        target_entropy=target if target == "auto" else float(target),
    )
    loss.make_value_estimator(gamma=float(s["gamma"]))
    groups = {
        "actor": (_params(loss.actor_network_params), ("loss_actor",)),
        "qvalue": (_params(loss.qvalue_network_params), ("loss_qvalue",)),
        "alpha": ([loss.log_alpha], ("loss_alpha",)),
    }
    return Agent(loss, actor, groups, SoftUpdate(loss, tau=float(s["off_policy"]["tau"])))


def _deterministic(nets: dict) -> TensorDictModule:
    return TensorDictModule(nets["policy"], in_keys=OBSERVATION_KEYS, out_keys=["action"])


def make_td3(nets: dict, action_spec, s: dict, device) -> Agent:
    td3 = s["td3"]
    actor = _deterministic(nets)
    loss = TD3Loss(
        actor,
        qvalue_module(nets["qvalue"]),
        action_spec=action_spec,
        num_qvalue_nets=2,
        policy_noise=float(td3["policy_noise"]),
        noise_clip=float(td3["noise_clip"]),
        loss_function="l2",
    )
    loss.make_value_estimator(gamma=float(s["gamma"]))
    groups = {
        "actor": (_params(loss.actor_network_params), ("loss_actor",)),
        "qvalue": (_params(loss.qvalue_network_params), ("loss_qvalue",)),
    }
    explore = gaussian_exploration(actor, action_spec, float(td3["exploration_sigma"]), 1, device)
    delay = int(td3["policy_delay"])
    return Agent(loss, explore, groups, SoftUpdate(loss, tau=float(s["off_policy"]["tau"])), delays={"actor": delay})


def make_ddpg(nets: dict, action_spec, s: dict, device) -> Agent:
    actor = _deterministic(nets)
    loss = DDPGLoss(actor, qvalue_module(nets["qvalue"]), loss_function="l2", delay_actor=True, delay_value=True)
    loss.make_value_estimator(gamma=float(s["gamma"]))
    groups = {
        "actor": (_params(loss.actor_network_params), ("loss_actor",)),
        "qvalue": (_params(loss.value_network_params), ("loss_value",)),
    }
    explore = gaussian_exploration(actor, action_spec, float(s["ddpg"]["exploration_sigma"]), 1, device)
    return Agent(loss, explore, groups, SoftUpdate(loss, tau=float(s["off_policy"]["tau"])))


def make_ppo(nets: dict, action_spec, s: dict, device) -> Agent:
    ppo = s["ppo"]
    actor = stochastic_actor(nets["policy"], action_spec, log_prob=True)
    value = TensorDictModule(nets["value"], in_keys=OBSERVATION_KEYS, out_keys=["state_value"])
    advantage = GAE(gamma=float(s["gamma"]), lmbda=float(ppo["gae_lambda"]), value_network=value, average_gae=False)
    loss = ClipPPOLoss(
        actor,
        value,
        clip_epsilon=float(ppo["clip_epsilon"]),
        entropy_coeff=float(ppo["entropy_coeff"]),
        critic_coeff=float(ppo["critic_coeff"]),
        loss_critic_type="l2",
        normalize_advantage=True,
    )
    groups = {
        "actor": (_params(loss.actor_network_params), ("loss_objective", "loss_entropy")),
        "value": (_params(loss.critic_network_params), ("loss_critic",)),
    }
    return Agent(loss, actor, groups, advantage=advantage, on_policy=True)


AGENTS = {"sac": make_sac, "td3": make_td3, "ddpg": make_ddpg, "ppo": make_ppo}
CRITICS = {"sac": "qvalue", "td3": "qvalue", "ddpg": "qvalue", "ppo": "value"}  # the critic network each one trains


def make_agent(name: str, nets: dict, action_spec, stock_cfg, device) -> Agent:
    return AGENTS[name](nets, action_spec, plain(stock_cfg), device)
