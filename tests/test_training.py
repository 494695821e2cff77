"""Algorithm 1 as run: its schedule, the stop rule, NaN, and train.py itself (resume, bad checkpoints and
run folders: tests/test_runfolder.py)."""

import json
import math
from pathlib import Path

import pytest
import torch
from hydra import compose, initialize_config_dir

from calligraphy.core.checkpoint import CHECKPOINT
from calligraphy.learn.exploration import SharedOUNoise
from calligraphy.learn.stopping import TerminalThreshold
from calligraphy.learners.paper import Trainer
from calligraphy.learners.progress import NonFiniteLossError, RunProgress
from calligraphy.run.loop import run as run_loop
from calligraphy.run.state import restore

ROOT = Path(__file__).resolve().parents[1]
FAST = ["run.progress=false", "eval.at_end=false", "logger=none"]


def config(*overrides):
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        return compose("config", overrides=["+experiment=smoke", "device=cpu", *FAST, *overrides])


def test_schedule_of_algorithm_1(tmp_path):
    cfg = config(
        "algorithm.gan.pretrain_iterations=7",
        "algorithm.actor_critic.max_iterations=25",
        "algorithm.actor_critic.discriminator_every=10",
        "algorithm.exploration.reset_every=8",
        "algorithm.stop.min_iterations=1000",  # the cap ends this run
    )
    trainer = Trainer(cfg)
    summary = run_loop(trainer, RunProgress(), tmp_path, show_progress=False)
    counts = summary["counts"]
    assert counts["generator"] == 2 * 7  # generator twice per GAN iteration
    assert counts["discriminator_refreshes"] == 2  # at t = 10 and 20
    assert counts["discriminator"] == 7 + 2 * 5  # once per GAN iteration + 5 per refresh
    assert counts["actor"] == 25  # every actor-critic iteration
    assert counts["critic"] == 12  # every second: t = 2, 4, ..., 24
    assert summary["ou_resets"] == 3  # 25 advances, a reset before advances 9, 17, 25
    assert summary["stopped_by"] == "max_iterations"
    assert (tmp_path / CHECKPOINT).is_file()


def test_ou_noise_is_one_process_shared_by_the_batch():
    ou = SharedOUNoise(18, theta=0.15, sigma=0.2, reset_every=1000, seed=0)
    from tensordict import TensorDict

    td = TensorDict({"action": torch.full((64, 18), 0.5)}, [64])
    ou(td)
    noise = td["action"] - 0.5
    assert torch.allclose(noise, noise[:1].expand_as(noise))  # the same x_t for every stroke
    states = [ou.advance().clone() for _ in range(3000)]
    x = torch.stack(states[:999])
    # OU with theta 0.15, sigma 0.2, dt 1: stationary std sigma / sqrt(2 theta - theta^2) ~ 0.38, lag-1 corr 0.85
    assert 0.25 < x.std().item() < 0.5
    corr = torch.corrcoef(torch.stack([x[:-1].flatten(), x[1:].flatten()]))[0, 1].item()
    assert 0.75 < corr < 0.92
    assert int(ou.resets) == 3


def test_stop_rule_on_a_synthetic_loss_curve():
    rule = TerminalThreshold(tau_d=0.03, tau_s=0.06, lag=100, window=1)
    stop_at = None
    for t in range(1, 3001):
        loss = 1.0 + 10.0 * math.exp(-t / 200.0)  # decays to a plateau
        score = -2.0 - 3.0 * math.exp(-t / 100.0)
        if rule.update(loss, score):
            stop_at = t
            break
    # R_d(t) = |L(t-100) - L(t)| / L(t-100) <= 0.03 first holds at t = 1060 (R_s holds earlier)
    expect = next(
        t
        for t in range(101, 3001)
        if abs(
            (1 + 10 * math.exp(-(t - 100) / 200) - 1 - 10 * math.exp(-t / 200)) / (1 + 10 * math.exp(-(t - 100) / 200))
        )
        <= 0.03
    )
    assert stop_at == expect
    assert stop_at == 1060
    never = TerminalThreshold(lag=11, window=1)  # odd lag: each value meets the other level
    assert not any(never.update(1.0 + (t % 2), -1.0) for t in range(500))  # oscillating losses never stop it


def test_nan_loss_stops_with_a_checkpoint(tmp_path, monkeypatch):
    trainer = Trainer(config())
    real_step = trainer.losses["critic"].forward

    def poisoned(td):
        out = real_step(td)
        out["loss_critic"] = out["loss_critic"] * float("nan")
        return out

    monkeypatch.setattr(trainer.losses["critic"], "forward", poisoned)
    with pytest.raises(NonFiniteLossError, match="critic loss became nan at actor_critic iteration 2") as err:
        run_loop(trainer, RunProgress(), tmp_path, show_progress=False)
    assert f"the checkpoint {tmp_path / CHECKPOINT} (actor-critic iteration 0)" in str(err.value)
    # nothing saved on the NaN: the checkpoint is the last one written before it (the phase change)
    state = torch.load(tmp_path / CHECKPOINT, weights_only=False)
    assert state["phase"] == "actor_critic" and state["ac_iteration"] == 0 and state["counts"].get("critic", 0) == 0
    assert all(torch.isfinite(v).all() for v in state["models"]["critic"].values())


def test_smoke_experiment_end_to_end(tmp_path, capsys, script):
    res = script("train.py", "+experiment=smoke", "run.progress=false", f"hydra.run.dir={tmp_path}/run")
    assert res.returncode == 0, res.stderr[-2000:]
    run = tmp_path / "run"
    summary = json.loads((run / "summary.json").read_text())
    assert summary["ac_iterations"] > 0 and "eval" in summary
    for name in ("config.yaml", CHECKPOINT, "eval.json"):
        assert (run / name).is_file(), name
    assert list((run / "images").glob("*.png"))
    assert (run / "logs" / "scalars" / "train" / "loss_actor.csv").is_file()
    # the evaluation CLI on the run folder, and its rescoring from written.pt alone (no checkpoint)
    from calligraphy.eval.__main__ import main as eval_main

    eval_main([str(run), "--json"])
    out = json.loads(capsys.readouterr().out)
    for part in ("end", "start", "floor", "fidelity_end", "fidelity_start", "fidelity_oracle", "fidelity_fit"):
        assert "all" in out[part], part
    assert out["end"]["all"]["fid_stroke"] is not None and 0 <= out["fidelity_end"]["all"]["iou"] <= 1
    # the fitter writes the test strokes far better than the oracle's median replay (0.82 at full scale)
    assert out["fidelity_fit"]["all"]["iou"] > max(0.9, out["fidelity_oracle"]["all"]["iou"])
    (run / CHECKPOINT).unlink()
    eval_main([str(run), "--json"])
    again = json.loads(capsys.readouterr().out)
    assert again["end"]["all"]["fid_stroke"] == pytest.approx(out["end"]["all"]["fid_stroke"])
    assert again["fidelity_end"] == out["fidelity_end"]  # kept from the first evaluation


def test_hydra_names_bad_overrides(script):
    res = script("train.py", "+experiment=no_such_experiment")
    assert res.returncode != 0 and "no_such_experiment" in res.stderr
    res = script("train.py", "+experiment=smoke", "algorithm.no_such_key=1")
    assert res.returncode != 0 and "no_such_key" in res.stderr


def test_replay_buffer_option_feeds_the_critic_and_is_checkpointed(tmp_path):
    trainer = Trainer(config("algorithm.replay_buffer.enabled=true", "algorithm.replay_buffer.size=200"))
    summary = run_loop(trainer, RunProgress(), tmp_path, show_progress=False)
    assert len(trainer.replay) == 200  # 30 iterations x 16 strokes, capped at the buffer size
    assert summary["counts"]["critic"] == 15
    state = torch.load(tmp_path / CHECKPOINT, weights_only=False)
    again = Trainer(config("algorithm.replay_buffer.enabled=true", "algorithm.replay_buffer.size=200"))
    assert restore(again, state).counts == summary["counts"]
    assert len(again.replay) == 200
    assert torch.equal(again.replay[:5]["action"], trainer.replay[:5]["action"])


def test_every_network_can_have_its_own_learning_rate(tmp_path):
    """algorithm.<net>_lr (null: algorithm.lr, the paper's one rate): the NaN hint's remedy, per network."""
    rates = {"actor": 1e-4, "critic": 5e-4, "generator": 2e-4, "discriminator": 3e-4}
    trainer = Trainer(config(*(f"algorithm.{k}_lr={v}" for k, v in rates.items())))
    assert {k: opt.param_groups[0]["lr"] for k, opt in trainer.opt.items()} == rates
    default = Trainer(config("algorithm.lr=0.002"))
    assert {opt.param_groups[0]["lr"] for opt in default.opt.values()} == {0.002}


def test_ou_noise_one_process_per_stroke_when_not_shared(tmp_path):
    """exploration.shared=false (not the paper's reading): each batch position has its own OU process."""
    ou = SharedOUNoise(18, theta=0.15, sigma=0.2, reset_every=1000, seed=0, batch_size=64)
    from tensordict import TensorDict

    td = TensorDict({"action": torch.full((64, 18), 0.5)}, [64])
    ou(td)
    noise = td["action"] - 0.5
    assert noise.std(dim=0).min() > 0.05  # the strokes of a batch move apart
    trainer = Trainer(config("algorithm.exploration.shared=false"))
    trainer.ac_iteration_step(RunProgress(phase="actor_critic"))
    assert trainer.noise.state.shape == (trainer.batch, trainer.action_dim)
    assert trainer.noise.state.std(dim=0).min() > 0


def test_an_unconditional_model_trains(tmp_path):
    """model.conditional=false: no label embedding in any network (one model for whatever it is shown)."""
    trainer = Trainer(config("model.conditional=false"))
    assert not any("embed" in name for net in trainer.nets.values() for name, _ in net.named_parameters())
    progress = RunProgress()
    trainer.gan_iteration_step(progress)
    progress.gan_done()
    progress.start_actor_critic(trainer.nets["actor"].state_dict())
    trainer.ac_iteration_step(progress)
    assert math.isfinite(progress.metrics["train/loss_actor"]) and math.isfinite(
        progress.metrics["train/loss_discriminator"]
    )


def test_flush_denormal_option_flushes_on_the_cpu_and_is_off_by_default():
    """run.flush_denormal=true: a denormal float (below 1.2e-38) computes as 0; the default keeps it."""
    from omegaconf import OmegaConf

    from calligraphy.run.training import _flush_denormals

    tiny = torch.tensor([1e-39])
    assert compose_default_run().flush_denormal is False
    _flush_denormals(OmegaConf.create({"run": {"flush_denormal": False}}))
    assert float(tiny * 1.0) > 0
    try:
        _flush_denormals(OmegaConf.create({"run": {"flush_denormal": True}}))
        assert float(tiny * 1.0) == 0.0
    finally:
        torch.set_flush_denormal(False)
    assert float(tiny * 1.0) > 0


def compose_default_run():
    from hydra import compose, initialize_config_dir

    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        return compose("config").run
