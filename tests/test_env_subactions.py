"""CalligraphyEnv with sub-actions: K = 1 is the paper's single-step env, number for number; K > 1 writes a
stroke in K steps that continue the brush path, with terminal, dense and per-step rewards."""

import pytest
import torch
from torchrl.envs.utils import check_env_specs

from envs import CalligraphyEnv, RobotWriter, ServoModel, WriterConfig
from envs.env import StrokeSource
from envs.rewards import StepScore, cosine_similarity, iou


def small_source(n=20, classes=("a", "b", "c")):
    g = torch.Generator().manual_seed(0)
    return StrokeSource((torch.rand(n, 1, 32, 32, generator=g) > 0.8).float(), torch.arange(n) % len(classes), classes)


def stroke_actions(b, seed=0):
    """(b, 18) actions of strokes inside the arm's reach: x across the area, y and press random."""
    g = torch.Generator().manual_seed(seed)
    a = 0.2 + 0.6 * torch.rand(b, 6, 3, generator=g)
    a[..., 0] = torch.linspace(0.2, 0.8, 6)
    return a.reshape(b, 18)


@pytest.mark.parametrize("reward", ["cosine", "iou"])
def test_one_sub_action_is_the_single_step_env_number_for_number(reward):
    """sub_actions=1: the same states, written images (servo noise included), rewards and flags as the
    single-step env's definition: states drawn by randint from the seed's generator, the writer's write
    with the servo stream seeded seed + 1, reward = similarity(state, written), done after one step."""
    writer = WriterConfig(servo=ServoModel(noise_deg=1.0))
    source, seed, b = small_source(), 3, 6
    env = CalligraphyEnv(batch_size=b, source=source, writer=writer, seed=seed, reward=reward, sub_actions=1)
    robot = RobotWriter(writer)
    states, servo = torch.Generator().manual_seed(seed), torch.Generator().manual_seed(seed + 1)
    similarity = {"cosine": cosine_similarity, "iou": iou}[reward]
    for i in range(3):
        td = env.reset()
        idx = torch.randint(len(source.images), (b,), generator=states)
        assert torch.equal(td["observation"], source.images[idx]) and torch.equal(td["label"], source.labels[idx])
        action = stroke_actions(b, seed=i)
        out = env.step(td.set("action", action))["next"]
        want = robot.write(action, generator=servo)
        assert torch.equal(out["written"], want.image)
        assert torch.equal(out["reward"], similarity(source.images[idx], want.image).float())
        assert torch.equal(out["unreachable"], want.flagged[:, None])
        assert out["done"].all() and out["terminated"].all() and (out["step"] == 1).all()
        assert torch.equal(out["waypoints"].reshape(b, 18), action)


@pytest.mark.parametrize("k", [1, 2, 3, 6])
@pytest.mark.parametrize("timing", ["terminal", "dense", "per_step"])
def test_check_env_specs(k, timing):
    env = CalligraphyEnv(batch_size=4, source=small_source(), sub_actions=k, reward="iou", reward_timing=timing)
    assert env.action_spec.shape == (4, 18 // k)
    check_env_specs(env)


def test_k_steps_continue_the_path_and_end_with_the_whole_stroke():
    """K = 3: each step adds the next two waypoints; the canvas after step t is the writing of the 2t
    waypoints given so far; after step 3 it is the single-step writing of the whole stroke."""
    b, k = 4, 3
    env = CalligraphyEnv(batch_size=b, source=small_source(), sub_actions=k, reward="iou")
    robot = RobotWriter(WriterConfig())
    action = stroke_actions(b)
    td = env.reset()
    inks = []
    for t in range(k):
        td["action"] = action[:, 6 * t : 6 * (t + 1)]
        td = env.step(td)
        out = td["next"]
        given = 2 * (t + 1)
        assert torch.equal(out["written"], robot.write(action[:, : 3 * given], n_waypoints=given).image)
        assert (out["step"] == t + 1).all() and bool(out["done"].all()) == (t == k - 1)
        inks.append(out["written"].sum())
        td = td["next"]
    assert inks[0] < inks[1] < inks[2]  # the stroke grows
    assert torch.equal(td["written"], robot.write(action).image)
    with pytest.raises(ValueError, match="ended after 3 steps"):
        env.step(td.set("action", action[:, :6]))


def test_rewards_dense_terminal_and_per_step():
    """dense: the IoU's changes, which sum to the final IoU (the blank board scores 0 against a stroke);
    terminal: 0 before the last step, the final IoU at it; per_step: the IoU after every step."""
    b, k = 4, 3
    rollouts = {}
    for timing in ("terminal", "dense", "per_step"):
        env = CalligraphyEnv(batch_size=b, source=small_source(), sub_actions=k, reward="iou", reward_timing=timing)
        td = env.reset()
        rewards, scores = [], []
        for t in range(k):
            td = env.step(td.set("action", stroke_actions(b)[:, 6 * t : 6 * (t + 1)]))["next"]
            rewards.append(td["reward"])
            scores.append(iou(td["observation"], td["written"]))
        rollouts[timing] = torch.stack(rewards), torch.stack(scores)
    dense, scores = rollouts["dense"]
    assert torch.allclose(dense.sum(0), scores[-1], atol=1e-6)
    assert torch.allclose(dense, scores - torch.cat([torch.zeros_like(scores[:1]), scores[:-1]]), atol=1e-6)
    terminal, _ = rollouts["terminal"]
    assert (terminal[:-1] == 0).all() and torch.equal(terminal[-1], scores[-1])
    assert torch.equal(rollouts["per_step"][0], scores)


class StepAndLabel(StepScore):
    """A step score that reports what it was given: step + 10 * label."""

    def __call__(self, target, canvas, step, label):
        return (step + 10 * label[:, None]).float()


def test_a_step_score_sees_the_step_and_the_class():
    env = CalligraphyEnv(
        batch_size=4, source=small_source(), sub_actions=2, reward=StepAndLabel(), reward_timing="per_step"
    )
    td = env.reset()
    assert torch.equal(td["score"], 10 * td["label"][:, None].float())
    out = env.step(td.set("action", stroke_actions(4)[:, :9]))["next"]
    assert torch.equal(out["reward"], 1 + 10 * td["label"][:, None].float())


def test_six_steps_start_with_a_dab():
    """K = n_waypoints: the first step is a single waypoint, the brush set down at one place."""
    env = CalligraphyEnv(batch_size=2, source=small_source(), sub_actions=6)
    td = env.reset()
    out = env.step(td.set("action", torch.tensor([[0.5, 0.5, 0.5], [0.3, 0.6, 0.2]])))["next"]
    assert out["written"].isfinite().all() and (out["written"].flatten(1).sum(1) > 0).all()


def test_a_rollout_resets_after_k_steps():
    env = CalligraphyEnv(batch_size=3, source=small_source(), sub_actions=3)
    torch.manual_seed(0)
    roll = env.rollout(6, break_when_any_done=False)
    assert roll["next", "step"][:, :, 0].tolist() == [[1, 2, 3, 1, 2, 3]] * 3
    assert roll["next", "done"][:, :, 0].tolist() == [[False, False, True] * 2] * 3


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"sub_actions": 4}, "must divide the stroke's 6 waypoints"),
        ({"sub_actions": 0}, r"sub_actions must be an integer in \[1, 6\]"),
        ({"sub_actions": 7}, r"sub_actions must be an integer in \[1, 6\]"),
        ({"reward_timing": "sometimes"}, "unknown reward_timing"),
        ({"reward": 3}, "reward must be a name"),
    ],
)
def test_bad_settings_are_named(kwargs, match):
    with pytest.raises(ValueError, match=match):
        CalligraphyEnv(batch_size=2, source=small_source(), **kwargs)


def test_a_sub_action_of_the_wrong_size_is_named():
    env = CalligraphyEnv(batch_size=2, source=small_source(), sub_actions=3)
    with pytest.raises(ValueError, match=r"action must have shape \(batch, 6\)"):
        env.step(env.reset().set("action", torch.full((2, 18), 0.5)))
