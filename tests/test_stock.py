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
    "algorithm.stock.sample_size=32",
    "algorithm.stock.hidden=32",
    "model.discriminator_channels=[4,8]",
    "model.discriminator_hidden=16",
    "data.max_per_class=4",
]


OFF_POLICY_TINY = ["algorithm.stock.off_policy.init_random_frames=0"]  # SAC, TD3, DDPG; PPO keeps no replay


def tiny(algorithm, *overrides, env="dense_fidelity", k=3):
    off_policy = OFF_POLICY_TINY if algorithm != "ppo" else []
    overrides = [o for o in overrides if algorithm != "ppo" or ".off_policy." not in o]
    cfg = compose_config(
        [f"algorithm={algorithm}", f"env={env}", f"env.sub_actions={k}", *TINY, *off_policy, *overrides]
    )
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


LEARNS = [
    "data.classes=[s]",
    "data.max_per_class=3",
    "algorithm.stock.off_policy.updates_per_step=4",
    "algorithm.stock.off_policy.init_random_frames=160",
    "algorithm.lr=0.001",
]


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_a_tiny_run_learns(algorithm):
    """60 collections on three strokes of one class (K = 1, dense IoU), the first 10 of uniformly random actions
    for the off-policy ones: the critic's loss falls, and the reward rises: the IoU of the strokes the run writes
    (its last 20 collections against its first 10) for TD3, DDPG and PPO, and the IoU of the trained policy
    without exploration against the untrained one for SAC and PPO.  (At this budget SAC's sampled strokes are
    still as spread as at the start, and TD3's and DDPG's policies without their noise no better than untrained.)"""
    torch.manual_seed(0)
    tr = tiny(algorithm, *LEARNS, k=1)
    x, y = tr.train_ds.images, tr.train_ds.labels
    start = float(iou(x, tr.write(tr.policy(x, y))).mean())
    p, critic, written = RunProgress(), [], []
    for _ in range(60):
        tr.ac_iteration_step(p)
        p.ac_done()
        critic.append(p.last_critic_loss)
        written.append(p.metrics["train/iou"])
    end = float(iou(x, tr.write(tr.policy(x, y))).mean())
    losses = [c for c in critic if c == c]  # the off-policy ones' first (random) collections take no update
    assert sum(losses[-5:]) < sum(losses[:5]), losses
    if algorithm != "sac":
        assert sum(written[-20:]) / 20 > sum(written[:10]) / 10 + 0.02, written
    if algorithm in ("sac", "ppo"):
        assert end > start + 0.05, (start, end)


@pytest.mark.parametrize(
    "overrides, match",
    [
        (["algorithm=paper", "env.sub_actions=3"], "algorithm=paper writes a stroke in one step"),
        (["algorithm=paper", "env=dense_fidelity"], "algorithm=paper writes a stroke in one step"),
        (["algorithm=sac"], "algorithm=sac needs env.reward"),
        (["algorithm=sac", "env=dense_fidelity", "env.sub_actions=4"], "must divide robot.n_waypoints=6"),
        (["algorithm=ppo", "env=terminal", "algorithm.stock.partial_strokes=fitted"], "oracle or fit"),
        (
            ["algorithm=ppo", "env=terminal", "algorithm.stock.off_policy.buffer_size=100"],
            "algorithm.stock.off_policy.buffer_size is set but algorithm=ppo would ignore it",
        ),
    ],
)
def test_bad_env_settings_are_named(overrides, match):
    with pytest.raises(ConfigError, match=match):
        check_config(compose_config(overrides))


def test_a_run_folder_trains_is_evaluated_and_writes(tmp_path, script):
    """train.py algorithm=td3 env=subaction_gan env.sub_actions=3: the run folder, eval.json with the fidelity of
    the policy written K steps at a time, policy.pt loaded alone writes a stroke, and the checkpoint restores
    the learner with the same policy.  train.py runs in this process (conftest's ``script``): what it writes
    is this test's business, not its process."""
    import json

    from calligraphy.nets.writers import load_policy
    from calligraphy.run.folder import load_run

    run = tmp_path / "run"
    args = ["algorithm=td3", "env=subaction_gan", "env.sub_actions=3", *TINY, "run.progress=false", "eval.fit=false"]
    args += ["algorithm.actor_critic.max_iterations=6", f"hydra.run.dir={run}"]
    res = script("train.py", *args)
    assert res.returncode == 0, res.stderr[-2000:]
    out = json.loads((run / "eval.json").read_text())
    assert out["trained"]["ac_iterations"] == 6 and 0 <= out["fidelity_end"]["all"]["iou"] <= 1
    assert out["end"]["all"]["fid_stroke"] is not None
    policy = load_policy(run)
    x = torch.zeros(2, 1, 32, 32)
    assert policy(x, torch.tensor([0, 1])).shape == (2, 18)
    # the checkpoint restores the whole learner (weights-only load): the same policy as policy.pt's
    trainer, progress = load_run(run)
    assert progress.ac_iteration == 6 and trainer.frames == 6 * 16 * 3
    labels = torch.tensor([0, 1])
    assert torch.equal(trainer.policy(x, labels), policy(x, labels))


def test_the_replay_buffer_is_in_the_checkpoint(tmp_path):
    """SAC's buffer after 3 collections: its rows written and its ring's position come back from the
    checkpoint (through the safe loader), the binary images kept as bool, and the resumed run trains on."""
    from calligraphy.core.checkpoint import save_atomic
    from calligraphy.core.safe_load import load_tensors

    tr, p = tiny("sac", "algorithm.stock.off_policy.buffer_size=100"), RunProgress()
    for _ in range(3):  # 3 x 48 frames: the ring of 100 has wrapped
        tr.ac_iteration_step(p)
        p.ac_done()
    state = tr.state_dict()
    assert state["replay"]["rows"]["observation"].dtype == torch.bool and "observation" in state["replay"]["binary"]
    path = save_atomic(state, tmp_path / "checkpoint.pt")
    again = tiny("sac", "algorithm.stock.off_policy.buffer_size=100")
    again.load_state_dict(load_tensors(path))
    again.start()
    assert len(again.replay) == len(tr.replay) == 100
    assert again.replay.writer.state_dict() == tr.replay.writer.state_dict() == {"_cursor": 44, "_write_count": 144}
    ours, theirs = (t.replay.storage[torch.arange(100)].exclude("index") for t in (again, tr))
    assert (ours == theirs).all()
    again.ac_iteration_step(RunProgress())
    assert len(again.replay) == 100 and again.replay.writer.state_dict()["_write_count"] == 192
