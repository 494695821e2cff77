"""Options beyond the paper for making the actor-critic learn: Gaussian exploration, structured
critics, several critic steps per iteration.  Each is off by default (the paper's behaviour)."""

from pathlib import Path

import pytest
import torch
from hydra import compose, initialize_config_dir
from tensordict import TensorDict

from calligraphy.exploration import GaussianNoise
from calligraphy.models import StructuredCritic
from calligraphy.trainer import Trainer

ROOT = Path(__file__).resolve().parents[1]


def config(*overrides):
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        return compose("config", overrides=["+experiment=smoke", "device=cpu", "run.progress=false", "eval.at_end=false", "logger=none", *overrides])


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


def test_options_run_and_count_critic_steps(tmp_path):
    cfg = config(
        "model.critic_arch=conv", "algorithm.exploration.type=gaussian", "algorithm.replay_buffer.enabled=true",
        "algorithm.actor_critic.critic_every=1", "algorithm.actor_critic.critic_steps=3",
        "algorithm.actor_critic.max_iterations=6", "algorithm.stop.min_iterations=1000",
    )
    summary = Trainer(cfg, tmp_path).run(progress=False)
    assert summary["counts"]["critic"] == 3 * 6
    assert isinstance(Trainer(cfg, tmp_path / "b").nets["critic"], StructuredCritic)


def test_replay_rescore_runs_with_the_discriminator_reward(tmp_path):
    cfg = config(
        "algorithm.replay_buffer.enabled=true", "algorithm.replay_buffer.rescore=true", "algorithm.actor_critic.critic_every=1",
        "algorithm.actor_critic.max_iterations=6", "algorithm.stop.min_iterations=1000",
    )
    trainer = Trainer(cfg, tmp_path)
    trainer.run(progress=False)
    assert ("next", "written") in trainer.replay.sample().keys(include_nested=True)
    assert trainer.counts["critic"] == 6
