"""Real strokes in part (the first t/K, in the data's writing order, with the robot's brush) and the
sub-action discriminator that judges canvases against them."""

import pytest
import torch

from calligraphy.data import StrokeDataset
from calligraphy.data.oracle import oracle_actions
from calligraphy.learn.partial_strokes import PartialStrokes, render_partial
from calligraphy.learn.subaction_reward import SubActionDiscriminator, SubActionScore, step_class
from calligraphy.nets.models import Discriminator
from envs import CalligraphyEnv, RobotWriter, WriterConfig
from losses import WGANDiscriminatorLoss


@pytest.fixture(scope="module")
def strokes():
    ds = StrokeDataset(split="train", max_per_class=6)
    writer = WriterConfig(on_unreachable="clamp")
    return ds, writer, oracle_actions(ds, writer).reshape(len(ds), 6, 3)


def test_the_whole_of_a_stroke_is_the_stroke_written(strokes):
    ds, cfg, wps = strokes
    robot = RobotWriter(cfg)
    for k in (1, 2, 3, 6):
        assert torch.equal(render_partial(robot, wps, k, k), robot.write(wps.reshape(len(ds), 18), check=False).image)


@pytest.mark.parametrize("k", [3, 6])
def test_a_partial_stroke_is_the_envs_canvas_after_t_steps_of_its_waypoints(strokes, k):
    """What D sees as real after step t is what the sub-action env shows after t steps whose actions are
    the real stroke's waypoints, and it grows with t (the data's writing order)."""
    ds, cfg, wps = strokes
    b, m = 8, 6 // k
    robot = RobotWriter(cfg)
    env = CalligraphyEnv(batch_size=b, source=ds.as_source(), writer=RobotWriter(cfg), sub_actions=k)
    td = env.reset()
    ink = []
    for t in range(1, k + 1):
        td = env.step(td.set("action", wps[:b, (t - 1) * m : t * m].reshape(b, 3 * m)))["next"]
        partial = render_partial(robot, wps[:b], t, k)
        assert torch.equal(td["written"], partial)
        ink.append(partial.flatten(1).sum(1))
    assert (ink[-1] > ink[0]).all()


def test_bad_steps_are_named(strokes):
    _, cfg, wps = strokes
    with pytest.raises(ValueError, match="K dividing 6 and 1 <= t <= K"):
        render_partial(RobotWriter(cfg), wps, 1, 4)
    with pytest.raises(ValueError, match="K dividing 6 and 1 <= t <= K"):
        render_partial(RobotWriter(cfg), wps, 0, 3)


def test_samples_are_real_strokes_of_the_class_and_step_asked(strokes):
    ds, cfg, wps = strokes
    partial = PartialStrokes(wps, ds.labels, 3, RobotWriter(cfg), "cpu")
    labels = torch.tensor([0, 5, 2, 2, 4])
    steps = torch.tensor([1, 3, 2, 1, 3])
    got = partial.sample(labels, steps, torch.Generator().manual_seed(0))
    for image, c, t in zip(got, labels, steps):
        pool = render_partial(RobotWriter(cfg), wps[ds.labels == c], int(t), 3)
        assert any(torch.equal(image, p) for p in pool)


def make_discriminator(n_classes, k):
    torch.manual_seed(0)
    return Discriminator((8, 16), 32, n_classes=n_classes * k, embed_dim=8)


def test_the_score_is_conditioned_on_the_step_and_zero_on_the_clean_board():
    d = make_discriminator(6, 3)
    score = SubActionScore(d, 3)
    canvas = (torch.rand(4, 1, 32, 32) > 0.7).float()
    label = torch.tensor([0, 1, 2, 5])
    s = {t: score(None, canvas, torch.full((4, 1), t), label) for t in range(4)}
    assert (s[0] == 0).all()
    assert not torch.allclose(s[1], s[2]) and not torch.allclose(s[2], s[3])
    assert torch.equal(s[2], d(canvas, step_class(label, torch.full((4,), 2), 3)))


def test_the_discriminator_learns_to_tell_real_partial_strokes_from_blots(strokes):
    """WGAN steps against canvases of random blots: its Wasserstein estimate (real - fake) rises."""
    ds, cfg, wps = strokes
    partial = PartialStrokes(wps, ds.labels, 3, RobotWriter(cfg), "cpu")
    d = make_discriminator(6, 3)
    from tensordict.nn import TensorDictModule

    loss = WGANDiscriminatorLoss(TensorDictModule(d, in_keys=["image", "label"], out_keys=["score"]))
    opt = torch.optim.Adam(d.parameters(), lr=1e-3, betas=(0.5, 0.9))
    trainer = SubActionDiscriminator(partial, loss, opt, steps=1, seed=0)
    g = torch.Generator().manual_seed(1)
    canvas = (torch.rand(32, 1, 32, 32, generator=g) > 0.5).float()
    label, step = torch.arange(32) % 6, 1 + torch.arange(32) % 3
    first = trainer.train(canvas, label, step)
    for _ in range(40):
        last = trainer.train(canvas, label, step)
    assert last["finite"] == 1.0
    assert last["wasserstein"] > first["wasserstein"] + 1.0
