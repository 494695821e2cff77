"""Options beyond the paper for making the actor-critic learn: Gaussian exploration, structured
critics, several critic steps per iteration.  Each is off by default (the paper's behaviour)."""

from pathlib import Path

import pytest
import torch
from hydra import compose, initialize_config_dir
from tensordict import TensorDict

from calligraphy.learn.exploration import GaussianNoise
from calligraphy.learners.paper import Trainer
from calligraphy.learners.progress import RunProgress
from calligraphy.nets.models import StructuredCritic
from calligraphy.run.loop import run as run_loop

ROOT = Path(__file__).resolve().parents[1]


def config(*overrides):
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        return compose(
            "config",
            overrides=[
                "+experiment=smoke",
                "device=cpu",
                "run.progress=false",
                "eval.at_end=false",
                "logger=none",
                *overrides,
            ],
        )


def test_gaussian_noise_is_per_stroke_and_clamped():
    noise = GaussianNoise(18, sigma=0.1, seed=0)
    td = TensorDict({"action": torch.full((256, 18), 0.5)}, [256])
    noise(td)
    d = td["action"] - 0.5
    assert 0.08 < d.std().item() < 0.12
    assert not torch.allclose(d[0], d[1])  # its own draw for every stroke
    td = TensorDict({"action": torch.ones(4, 18)}, [4])
    assert noise(td)["action"].max() <= 1.0


@pytest.mark.parametrize("image", ["conv", "flat"])
def test_structured_critic_shapes(image):
    c = StructuredCritic(32, 18, 16, n_classes=3, embed_dim=4, image=image, channels=(4, 8))
    assert c(torch.rand(5, 1, 32, 32), torch.rand(5, 18), torch.tensor([0, 1, 2, 0, 1])).shape == (5, 1)
    assert c(torch.rand(5, 1024), torch.rand(5, 18), torch.zeros(5, dtype=torch.long)).shape == (5, 1)


def test_defaults_are_the_papers(tmp_path):
    cfg = config()
    assert cfg.model.critic_arch == "mlp" and cfg.algorithm.actor_critic.critic_steps == 1
    assert cfg.algorithm.exploration.type == "ou"
    assert cfg.algorithm.gan.class_mismatch_fraction == 0.0


def test_class_mismatch_fakes_are_real_strokes_of_another_class(tmp_path):
    """With class_mismatch_fraction f, the first f of D's fakes are training strokes of a class other
    than the label they are scored under; the rest stay G(z); at 0 the fakes are G(z) alone."""
    trainer = Trainer(config("algorithm.gan.class_mismatch_fraction=0.5"))
    labels = trainer.sampler.sample_labels(16)
    fakes = trainer.sampler.fakes(labels)
    real, real_labels = trainer.sampler.images.flatten(1), trainer.sampler.labels
    for i in range(16):
        same = (real == fakes[i].flatten()).all(dim=1)
        if i < 8:
            assert same.any() and bool((real_labels[same] != labels[i]).all()), i
        else:
            assert not same.any(), i  # a generated image, not a training stroke
    plain = Trainer(config())
    assert not any(
        ((plain.sampler.images.flatten(1) == f.flatten()).all(dim=1)).any() for f in plain.sampler.fakes(labels)
    )


def test_options_run_and_count_critic_steps(tmp_path):
    cfg = config(
        "model.critic_arch=conv",
        "algorithm.exploration.type=gaussian",
        "algorithm.replay_buffer.enabled=true",
        "algorithm.actor_critic.critic_every=1",
        "algorithm.actor_critic.critic_steps=3",
        "algorithm.actor_critic.max_iterations=6",
        "algorithm.stop.min_iterations=1000",
    )
    summary = run_loop(Trainer(cfg), RunProgress(), tmp_path, show_progress=False)
    assert summary["counts"]["critic"] == 3 * 6
    assert isinstance(Trainer(cfg).nets["critic"], StructuredCritic)


def test_replay_rescore_runs_with_the_discriminator_reward(tmp_path):
    cfg = config(
        "algorithm.replay_buffer.enabled=true",
        "algorithm.replay_buffer.rescore=true",
        "algorithm.actor_critic.critic_every=1",
        "algorithm.actor_critic.max_iterations=6",
        "algorithm.stop.min_iterations=1000",
    )
    trainer = Trainer(cfg)
    progress = RunProgress()
    run_loop(trainer, progress, tmp_path, show_progress=False)
    assert ("next", "written") in trainer.replay[:].keys(include_nested=True)
    assert progress.counts["critic"] == 6


def test_inverting_gradients_move_a_saturated_actor_back():
    from tensordict.nn import TensorDictModule
    from torch import nn

    from losses import DeterministicPolicyGradientLoss

    class Fixed(nn.Module):  # logits as parameters: one saturated high, one in the middle
        def __init__(self):
            super().__init__()
            self.logits = nn.Parameter(torch.tensor([[12.0, 0.0]]))

        def forward(self, obs):
            return torch.sigmoid(self.logits).expand(len(obs), 2), self.logits.expand(len(obs), 2)

    class MinusA(nn.Module):  # C(s, a) = -sum(a): wants every action down
        def forward(self, obs, action):
            return -action.sum(-1, keepdim=True)

    actor = TensorDictModule(Fixed(), in_keys=["observation"], out_keys=["action", "action_logits"])
    critic = TensorDictModule(MinusA(), in_keys=["observation", "action"], out_keys=["state_action_value"])
    td = TensorDict({"observation": torch.zeros(4, 3)}, [4])
    for invert, expect_moves in ((False, False), (True, True)):
        actor.module.logits.grad = None
        DeterministicPolicyGradientLoss(actor, critic, invert_gradients=invert)(td)["loss_actor"].backward()
        g = actor.module.logits.grad[0]
        assert (abs(float(g[0])) > 0.5) == expect_moves  # sigmoid'(12) ~ 6e-6: no gradient without inverting
        assert float(g[1]) > 0  # descent lowers the middle one either way
