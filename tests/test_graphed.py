"""The CUDA-graph actor-critic iteration (calligraphy/graphed.py) makes the eager path's updates.

On CPU the graph's body runs without capture (the same code, the same order of random draws); on
CUDA it is captured and replayed.  Both are compared with ``Trainer``'s eager path through the TorchRL
env, parameter by parameter, across an OU reset, a discriminator refresh and both critic phases.
"""

from pathlib import Path

import pytest
import torch
from hydra import compose, initialize_config_dir

from calligraphy.checkpoint import CHECKPOINT
from calligraphy.graphed import GraphedActorCritic
from calligraphy.trainer import NonFiniteLossError, Trainer

ROOT = Path(__file__).resolve().parents[1]


def config(experiment, device, *overrides):
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        return compose(
            "config",
            overrides=[f"+experiment={experiment}", "budget=smoke", f"device={device}", "run.progress=false", "eval.at_end=false", "logger=none", *overrides],
        )


def graphed_trainer(cfg, folder, device):
    trainer = Trainer(cfg, folder)
    trainer._graphed = GraphedActorCritic(trainer, capture=device == "cuda")
    trainer.graph_note = "test"
    return trainer


def run_ac(trainer, n):
    torch.manual_seed(trainer.cfg.seed)  # the gradient penalty draws from torch's global generator
    while trainer.phase == "gan":
        if trainer.gan_iteration >= trainer.cfg.algorithm.gan.pretrain_iterations:
            trainer.phase = "actor_critic"
            break
        trainer.gan_iteration_step()
    for _ in range(n):
        trainer.ac_iteration_step()


GAUSSIAN = ("algorithm.exploration.type=gaussian", "model.critic_arch=conv", "algorithm.actor_critic.invert_gradients=true", "algorithm.actor_critic.logits_penalty=0.01")


@pytest.mark.parametrize("experiment, extra", [("paper", ()), ("ablation_cosine_ddpg", ()), ("conditional_reward", ()), ("paper", GAUSSIAN)])
def test_graphed_iteration_makes_the_eager_updates(tmp_path, device, experiment, extra):
    overrides = ["algorithm.actor_critic.discriminator_every=5", "algorithm.exploration.reset_every=4", *extra]
    eager = Trainer(config(experiment, device, "algorithm.cuda_graph=false", *overrides), tmp_path / "eager")
    graphed = graphed_trainer(config(experiment, device, *overrides), tmp_path / "graphed", device)
    n = 11  # two OU resets, two discriminator refreshes, critic on even iterations
    run_ac(eager, n)
    run_ac(graphed, n)
    assert graphed.counts == eager.counts and graphed.counts["actor"] == n and graphed.counts["critic"] == n // 2
    for name, net in eager.nets.items():
        theirs = dict(graphed.nets[name].named_parameters())
        for k, p in net.named_parameters():
            if device == "cpu":  # the same kernels in the same order: the same numbers
                torch.testing.assert_close(theirs[k], p, rtol=0, atol=1e-6, msg=lambda m: f"{name}.{k}: {m}")
            else:
                # CUDA picks other kernels inside a graph, so values differ by rounding, and a written pixel
                # at the binarisation threshold can flip; the discriminator, refreshed on written images,
                # then moves a few weights by ~1e-3 (measured on an H100: 13 of 33,280, at most 1.2e-3)
                torch.testing.assert_close(theirs[k], p, rtol=1e-3, atol=5e-3, msg=lambda m: f"{name}.{k}: {m}")
                assert ((theirs[k] - p).abs() > 1e-4).float().mean() < 1e-2, f"{name}.{k}: many weights differ"
    for k in ("train/loss_actor", "train/loss_critic", "train/reward", "train/ou_norm"):
        assert graphed.metrics[k] == pytest.approx(eager.metrics[k], rel=1e-3, abs=1e-5), k
    assert graphed.last_critic_loss == pytest.approx(eager.last_critic_loss, rel=1e-3, abs=1e-6)


def test_graphed_nan_guard_keeps_the_last_good_state(tmp_path, device):
    trainer = graphed_trainer(config("smoke", device), tmp_path, device)
    real = trainer.losses["critic"].forward

    def poisoned(td):
        out = real(td)
        out["loss_critic"] = out["loss_critic"] * float("nan")
        return out

    trainer.losses["critic"].forward = poisoned
    with pytest.raises(NonFiniteLossError, match="critic loss became nan at actor_critic iteration 2"):
        trainer.run(progress=False)
    # nothing saved on the NaN: the checkpoint is the last one written before it (the phase change)
    state = torch.load(tmp_path / CHECKPOINT, weights_only=False)
    assert state["phase"] == "actor_critic" and state["ac_iteration"] == 0 and state["counts"].get("critic", 0) == 0
    assert all(torch.isfinite(v).all() for v in state["models"]["critic"].values())


def test_graphed_path_reports_the_writer_errors(tmp_path, device):
    """An action the checked writer would refuse still stops the run with the writer's own message."""
    trainer = graphed_trainer(config("smoke", device), tmp_path, device)
    run_ac(trainer, 1)
    trainer._graphed.run = lambda: {**dict.fromkeys(("loss_actor", "loss_critic", "reward"), 0.0), "action_ok": 0.0, "unreachable": 0.0}
    trainer._graphed.action = lambda: torch.full((trainer.batch, 18), 2.0)
    with pytest.raises(ValueError, match=r"outside \[0, 1\]"):
        trainer.ac_iteration_step()


def test_cuda_graph_setting():
    with pytest.raises(ValueError, match="cannot use a CUDA graph: CUDA graphs need a CUDA device"):
        Trainer(config("smoke", "cpu", "algorithm.cuda_graph=true"), "unused").graphed()
    with pytest.raises(ValueError, match="must be auto, true or false"):
        Trainer(config("smoke", "cpu", "algorithm.cuda_graph=sometimes"), "unused").graphed()
    trainer = Trainer(config("smoke", "cpu"), "unused")
    assert trainer.graphed() is None and trainer.graph_note == "CUDA graphs need a CUDA device"
