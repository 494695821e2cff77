"""TorchRL's stock algorithms on the sub-action env (calligraphy/learners/stock.py): each loss's terms put gradients
on their own networks alone, the policy they train is the project's actor, a tiny run of each learns on the
CPU, and a run folder trains, checkpoints and is evaluated as any other."""

import warnings

import pytest
import torch

from calligraphy.config.check import ConfigError, check_config
from calligraphy.config.compose import compose_config
from calligraphy.learners.progress import RunProgress
from calligraphy.learners.registry import make_trainer
from envs.rewards import iou

ALGORITHMS = ["sac", "td3", "ddpg", "ppo"]
TINY = [
    "budget=smoke",
    "device=cpu",
    "logger=none",
    "algorithm.batch_size=16",
    "algorithm.stock.init_random_frames=0",
    "algorithm.stock.sample_size=32",
    "algorithm.stock.hidden=32",
    "model.discriminator_channels=[4,8]",
    "model.discriminator_hidden=16",
    "data.max_per_class=4",
]


def tiny(algorithm, *overrides, env="dense_fidelity", k=3):
    cfg = compose_config([f"algorithm={algorithm}", f"env={env}", f"env.sub_actions={k}", *TINY, *overrides])
    check_config(cfg)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # TorchRL's notes on the collector's future defaults
        return make_trainer(cfg)


def a_batch(tr):
    """A collection of the trainer's own, as its loss sees it (PPO's with its advantages)."""
    tr.start()
    batch = next(tr._batches)
    if tr.agent.on_policy:
        with torch.no_grad():
            tr.agent.advantage(batch)
        return batch.reshape(-1)
    return batch.reshape(-1)


def grads(params) -> list[bool]:
    return [p.grad is not None and bool(p.grad.abs().sum() > 0) for p in params]


@pytest.mark.parametrize("algorithm", ALGORITHMS)
@pytest.mark.parametrize("env", ["dense_fidelity", "subaction_gan"])
def test_each_loss_term_moves_its_own_networks_only(algorithm, env):
    tr = tiny(algorithm, env=env)
    td = a_batch(tr)
    names = list(tr.agent.groups)
    assert {"actor"} < set(names)
    for name in names:
        out = tr.agent.loss(td.clone())
        for opt in tr.opt.values():
            opt.zero_grad(set_to_none=True)
        sum(out[term] for term in tr.agent.groups[name][1]).backward()
        for other in names:
            moved = grads(tr.agent.groups[other][0])
            if other == name:
                assert any(moved), f"{name}'s terms put no gradient on its own network"
            else:
                assert not any(moved), f"{name}'s terms put gradients on {other}'s network"
        if env == "subaction_gan":  # the reward's discriminator is no loss's network
            assert not any(grads(tr.nets["discriminator"].parameters()))


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_the_policy_trained_is_the_projects_actor(algorithm):
    """An actor step moves the weights of nets['actor'] (the StrokeActor the evaluation and policy.pt use), and
    the StrokeActor's K steps are the env's: its waypoints written whole are the env's canvas after step K."""
    tr = tiny(algorithm)
    before = {k: v.clone() for k, v in tr.nets["actor"].state_dict().items()}
    tr.step_groups(tr.agent.loss(a_batch(tr)), ["actor"], RunProgress())
    after = tr.nets["actor"].state_dict()
    assert any(not torch.equal(before[k], after[k]) for k in before)
    env, policy = tr.env, tr.nets["policy"]
    td = env.reset()
    for _ in range(tr.k):
        with torch.no_grad():
            action = policy.deterministic(*(td[k] for k in ("observation", "written", "step", "waypoints", "label")))
        td = env.step(td.set("action", action))["next"]
    stroke = tr.policy(td["observation"], td["label"])
    assert torch.allclose(stroke, td["waypoints"].reshape(len(stroke), -1))
    assert torch.equal(tr.write(stroke), td["written"])


LEARNS = ["data.classes=[s]", "data.max_per_class=3", "algorithm.stock.updates_per_step=4", "algorithm.lr=0.001"]


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_a_tiny_run_learns(algorithm):
    """A few hundred updates on three strokes of one class: the critic's loss falls and the trained policy writes
    them closer (IoU) than the untrained one."""
    extra = ["algorithm.stock.sac.alpha_init=0.01"] if algorithm == "sac" else []
    tr = tiny(algorithm, *LEARNS, *extra, k=1)
    x, y = tr.train_ds.images, tr.train_ds.labels
    start = float(iou(x, tr.write(tr.policy(x, y))).mean())
    p, critic = RunProgress(), []
    for _ in range(40):
        tr.ac_iteration_step(p)
        p.ac_done()
        critic.append(p.last_critic_loss)
    end = float(iou(x, tr.write(tr.policy(x, y))).mean())
    assert sum(critic[-5:]) < sum(critic[:5])
    assert end > start + 0.05, (start, end)


@pytest.mark.parametrize(
    "overrides, match",
    [
        (["algorithm=paper", "env.sub_actions=3"], "algorithm=paper writes a stroke in one step"),
        (["algorithm=paper", "env=dense_fidelity"], "algorithm=paper writes a stroke in one step"),
        (["algorithm=sac"], "algorithm=sac needs env.reward"),
        (["algorithm=sac", "env=dense_fidelity", "env.sub_actions=4"], "must divide robot.n_waypoints=6"),
        (["algorithm=ppo", "env=terminal", "algorithm.stock.partial_strokes=fitted"], "oracle or fit"),
    ],
)
def test_bad_env_settings_are_named(overrides, match):
    with pytest.raises(ConfigError, match=match):
        check_config(compose_config(overrides))
