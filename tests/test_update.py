"""The actor-critic update (calligraphy/learn/ac_update.py) makes Algorithm 1's updates, captured or not.

On the CPU the update is compared with Algorithm 1's lines 12-17 written out op by op through the
TorchRL env (``reference_iteration``), parameter by parameter, across OU resets, discriminator
refreshes and both critic phases.  On CUDA the captured update (a CUDA graph) is compared with the
same function run uncaptured (``algorithm.cuda_graph=false``), the replay buffer and its re-scoring
included.
"""

from pathlib import Path

import pytest
import torch
from hydra import compose, initialize_config_dir
from tensordict import TensorDict

from calligraphy.core.checkpoint import CHECKPOINT
from calligraphy.learners.paper import Trainer
from calligraphy.learners.progress import NonFiniteLossError, RunProgress
from calligraphy.nets.models import pair
from calligraphy.run.loop import run as run_loop
from calligraphy.run.state import restore, state_of

ROOT = Path(__file__).resolve().parents[1]
CUDA = pytest.mark.skipif(not torch.cuda.is_available(), reason="no CUDA device")


def config(experiment, device, *overrides):
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        return compose(
            "config",
            overrides=[
                f"+experiment={experiment}",
                "budget=smoke",
                f"device={device}",
                "run.progress=false",
                "eval.at_end=false",
                "logger=none",
                *overrides,
            ],
        )


def reference_iteration(tr: Trainer, p: RunProgress) -> None:
    """Lines 12-17 of Algorithm 1 through the TorchRL env and the losses, one operation at a time."""
    ac = tr.cfg.algorithm.actor_critic
    t = p.ac_iteration + 1
    state, labels = tr.sampler.states(tr.batch)
    td = tr.env.reset(TensorDict({"observation": state, "label": labels}, batch_size=[tr.batch], device=tr.device))
    with torch.no_grad():
        tr.modules["actor"](td)
        if tr.noise is not None:
            tr.noise(td)
    td = tr.env.step(td)
    if tr.uses_discriminator:
        written = td["next", "written"]
        with torch.no_grad():
            td["next", "reward"] = tr.nets["discriminator"](pair(state, written) if tr.paired else written, labels)
    if t % ac.actor_every == 0:
        tr.eager_step("actor", tr.losses["actor"](td), p)
    if t % ac.critic_every == 0:
        out = tr.losses["critic"](td)
        tr.eager_step("critic", out, p)
        p.critic_stepped(float(out["loss_critic"].detach()))
    if ac.discriminator_every and t % ac.discriminator_every == 0 and tr.uses_discriminator:
        tr.refresh_discriminator(p)
    p.note(reward=float(td["next", "reward"].mean()))
    p.ac_done()


def ac_iteration(tr: Trainer, p: RunProgress) -> bool:
    """One actor-critic iteration as the loop makes it."""
    stop = tr.ac_iteration_step(p)
    p.ac_done()
    return stop


def to_actor_critic(trainer) -> RunProgress:
    """GAN pre-training as the loop makes it; the progress at the first actor-critic iteration."""
    torch.manual_seed(trainer.cfg.seed)  # the gradient penalty draws from torch's global generator
    p = RunProgress()
    while p.gan_iteration < trainer.cfg.algorithm.gan.pretrain_iterations:
        trainer.gan_iteration_step(p)
        p.gan_done()
    p.start_actor_critic(trainer.nets["actor"].state_dict())
    return p


def assert_same_parameters(a: Trainer, b: Trainer, exact: bool) -> None:
    for name, net in a.nets.items():
        theirs = dict(b.nets[name].named_parameters())
        for k, p in net.named_parameters():
            if exact:  # the same kernels in the same order: the same numbers
                torch.testing.assert_close(
                    theirs[k], p, rtol=0, atol=1e-6, msg=lambda m, at=f"{name}.{k}": f"{at}: {m}"
                )
            else:
                # CUDA picks other kernels inside a graph, so values differ by rounding, and a written pixel
                # at the binarisation threshold can flip; the discriminator, refreshed on written images,
                # then moves a few weights by ~1e-3 (measured on an H100: 13 of 33,280, at most 1.2e-3)
                torch.testing.assert_close(
                    theirs[k], p, rtol=1e-3, atol=5e-3, msg=lambda m, at=f"{name}.{k}": f"{at}: {m}"
                )
                assert ((theirs[k] - p).abs() > 1e-4).float().mean() < 1e-2, f"{name}.{k}: many weights differ"


GAUSSIAN = (
    "algorithm.exploration.type=gaussian",
    "model.critic_arch=conv",
    "algorithm.actor_critic.invert_gradients=true",
    "algorithm.actor_critic.logits_penalty=0.01",
)
SCHEDULE = ("algorithm.actor_critic.discriminator_every=5", "algorithm.exploration.reset_every=4")


@pytest.mark.parametrize(
    "experiment, extra", [("paper", ()), ("ablation_cosine_ddpg", ()), ("conditional_reward", ()), ("paper", GAUSSIAN)]
)
def test_update_makes_algorithm_1s_updates(tmp_path, experiment, extra):
    reference = Trainer(config(experiment, "cpu", *SCHEDULE, *extra))
    trainer = Trainer(config(experiment, "cpu", *SCHEDULE, *extra))
    n = 11  # two OU resets, two discriminator refreshes, critic on even iterations
    progress = {}
    for tr, iteration in ((reference, reference_iteration), (trainer, ac_iteration)):
        p = progress[tr] = to_actor_critic(
            tr
        )  # one after the other: the gradient penalty draws from torch's global generator
        for _ in range(n):
            iteration(tr, p)
    ref, mine = progress[reference], progress[trainer]
    assert mine.counts == ref.counts and mine.counts["actor"] == n and mine.counts["critic"] == n // 2
    assert_same_parameters(reference, trainer, exact=True)
    for k in ("train/loss_actor", "train/loss_critic", "train/reward"):
        assert mine.metrics[k] == pytest.approx(ref.metrics[k], rel=1e-5, abs=1e-6), k
    assert mine.last_critic_loss == pytest.approx(ref.last_critic_loss, rel=1e-5, abs=1e-7)


@CUDA
@pytest.mark.parametrize(
    "experiment, extra",
    [
        ("paper", ()),
        ("conditional_reward", ()),
        ("paper", ("learner=stable_adversarial",)),
        ("paper", ("learner=class_aware",)),
    ],
)
def test_captured_update_makes_the_uncaptured_updates(tmp_path, experiment, extra):
    eager = Trainer(config(experiment, "cuda", "algorithm.cuda_graph=false", *SCHEDULE, *extra))
    graphed = Trainer(config(experiment, "cuda", *SCHEDULE, *extra))
    progress = {}
    for tr in (eager, graphed):
        p = progress[tr] = to_actor_critic(tr)
        for _ in range(11):
            ac_iteration(tr, p)
    assert graphed.update.graph_note == "captured" and eager.update.graph_note == "algorithm.cuda_graph=false"
    assert progress[graphed].counts == progress[eager].counts
    assert_same_parameters(eager, graphed, exact=False)
    for k in ("train/loss_actor", "train/loss_critic", "train/reward"):
        assert progress[graphed].metrics[k] == pytest.approx(progress[eager].metrics[k], rel=1e-3, abs=1e-4), k


def test_replayed_critic_steps_are_counted_and_resumed(tmp_path, device):
    over = ("learner=stable_adversarial", "algorithm.replay_buffer.size=40", "algorithm.gan.pretrain_iterations=2")
    trainer = Trainer(config("paper", device, *over))
    p = to_actor_critic(trainer)
    for _ in range(4):
        ac_iteration(trainer, p)
    assert p.counts["critic"] == 4 * 2 and len(trainer.replay) == 40  # 4 x 16 rows, the last 40 kept
    assert ("next", "written") in trainer.replay[:].keys(include_nested=True)  # re-scored when read
    again = Trainer(config("paper", device, *over))
    assert restore(again, state_of(trainer, p)).counts == p.counts
    assert again.replay.count == trainer.replay.count
    assert torch.equal(again.replay[:]["action"], trainer.replay[:]["action"])


def test_nan_guard_keeps_the_last_good_state(tmp_path, device):
    trainer = Trainer(config("smoke", device))
    real = trainer.losses["critic"].forward

    def poisoned(td):
        out = real(td)
        out["loss_critic"] = out["loss_critic"] * float("nan")
        return out

    trainer.losses["critic"].forward = poisoned
    with pytest.raises(NonFiniteLossError, match="critic loss became nan at actor_critic iteration 2"):
        run_loop(trainer, RunProgress(), tmp_path, show_progress=False)
    # nothing saved on the NaN: the checkpoint is the last one written before it (the phase change)
    state = torch.load(tmp_path / CHECKPOINT, weights_only=False)
    assert state["phase"] == "actor_critic" and state["ac_iteration"] == 0 and state["counts"].get("critic", 0) == 0
    assert all(torch.isfinite(v).all() for v in state["models"]["critic"].values())


def test_update_reports_the_writer_errors(tmp_path):
    """An action the checked writer would refuse still stops the run with the writer's own message."""
    trainer = Trainer(config("smoke", "cpu"))
    p = to_actor_critic(trainer)
    ac_iteration(trainer, p)
    bad = {**dict.fromkeys(("loss_actor", "loss_critic", "reward"), 0.0), "action_ok": 0.0, "unreachable": 0.0}
    trainer.update.last_action = torch.full((trainer.batch, 18), 2.0)
    trainer.update.__class__ = type(
        "Refused", (trainer.update.__class__,), {"__call__": lambda self, actor, critic: bad}
    )
    with pytest.raises(ValueError, match=r"outside \[0, 1\]"):
        ac_iteration(trainer, p)
    trainer.update.last_action = torch.full((trainer.batch, 18), float("nan"))
    with pytest.raises(NonFiniteLossError, match="actions became non-finite"):
        ac_iteration(trainer, p)


def test_cuda_graph_setting():
    with pytest.raises(ValueError, match="cannot use a CUDA graph: CUDA graphs need a CUDA device"):
        Trainer(config("smoke", "cpu", "algorithm.cuda_graph=true"))
    with pytest.raises(ValueError, match="must be auto, true or false"):
        Trainer(config("smoke", "cpu", "algorithm.cuda_graph=sometimes"))
    trainer = Trainer(config("smoke", "cpu"))
    assert trainer.update.capture is False and trainer.update.graph_note == "CUDA graphs need a CUDA device"
    assert trainer.graph_notes() == dict.fromkeys(("cuda_graph", "gan_cuda_graph"), "CUDA graphs need a CUDA device")


def test_resume_is_exact_with_servo_noise_on_the_camera_path(tmp_path):
    """A run resumed from its state mid actor-critic ends with the parameters of the uninterrupted run,
    with the camera's sensor noise and the servo noise drawing from their own generators."""
    over = (
        "robot.path=camera",
        "robot.servo.noise_deg=0.5",
        "algorithm.batch_size=4",
        "data.max_per_class=10",
        "algorithm.gan.pretrain_iterations=2",
        "algorithm.actor_critic.critic_every=1",
    )
    whole = Trainer(config("smoke", "cpu", *over))
    p = to_actor_critic(whole)
    for _ in range(2):
        ac_iteration(whole, p)
    part = Trainer(config("smoke", "cpu", *over))
    p = to_actor_critic(part)
    ac_iteration(part, p)
    state = state_of(part, p)
    torch.manual_seed(12345)  # whatever ran in between: the state, not the process, decides what follows
    resumed = Trainer(config("smoke", "cpu", *over))
    p = restore(resumed, state)
    assert p.ac_iteration == 1 and p.saved_at == "actor-critic iteration 1"
    ac_iteration(resumed, p)  # draws the camera's and the servo's noise from the restored generators
    assert resumed.update.graph_note == "CUDA graphs need a CUDA device" and whole.env.writer.camera is not None
    assert_same_parameters(whole, resumed, exact=True)


def test_replay_ring_loads_a_torchrl_replay_buffer_checkpoint():
    """Run folders from before the ring kept TorchRL's TensorDictReplayBuffer state: they resume."""
    from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

    from calligraphy.learn.replay import ReplayRing

    keys = ["observation", "label", "action", ("next", "reward")]
    rb = TensorDictReplayBuffer(storage=LazyTensorStorage(10), batch_size=4)
    for i in range(3):  # 12 rows into 10 slots: the ring has wrapped
        rb.extend(
            TensorDict(
                {
                    "observation": torch.full((4, 1, 2, 2), float(i)),
                    "label": torch.arange(4) + 4 * i,
                    "action": torch.rand(4, 3),
                    ("next", "reward"): torch.rand(4, 1),
                },
                batch_size=[4],
            )
        )
    ring = ReplayRing(10, keys, torch.device("cpu"))
    ring.load_state_dict(rb.state_dict())
    assert len(ring) == 10 and ring.count == 12
    for key in keys:
        assert torch.equal(ring[:][key], rb[:][key]), key
    slots, _ = ring.plan(4, 1, torch.Generator().manual_seed(0))
    assert slots.tolist() == [2, 3, 4, 5]  # the next write goes where TorchRL's cursor was


def test_replay_ring_checkpoint_holds_only_the_rows_written(tmp_path):
    """A ring of 10,000 rows with 8 written saves 8 rows, and loads them back into a ring of its size."""
    from calligraphy.learn.replay import ReplayRing

    ring = ReplayRing(10_000, ["observation", "label"], torch.device("cpu"))
    slots, _ = ring.plan(8, 1, torch.Generator().manual_seed(0))
    rows = TensorDict({"observation": torch.rand(8, 1, 32, 32), "label": torch.arange(8)}, batch_size=[8])
    ring.write(slots, rows)
    torch.save(ring.state_dict(), tmp_path / "ring.pt")
    assert (tmp_path / "ring.pt").stat().st_size < 100 * 8 * 32 * 32 * 4 / 10  # 8 rows, not 10,000 (41 MB)
    again = ReplayRing(10_000, ["observation", "label"], torch.device("cpu"))
    again.load_state_dict(torch.load(tmp_path / "ring.pt", weights_only=False))
    assert len(again) == 8 and again.count == 8 and torch.equal(again[:]["observation"], rows["observation"])


class RefusedCapture:
    """tensordict's CudaGraphModule as the updates see it (its call counter), with a capture that fails."""

    def __init__(self, fn, **kwargs):
        self.fn, self.counter = fn, 0

    def __call__(self, td):
        from calligraphy.learn.capture import WARMUP

        if self.counter == WARMUP - 1:
            raise RuntimeError("operation not permitted when stream is capturing")
        self.counter += 1
        return self.fn(td)


def test_a_refused_capture_falls_back_to_the_uncaptured_update(tmp_path, monkeypatch):
    """``algorithm.cuda_graph=auto``: a capture the driver refuses warns, and the same draws run
    uncaptured, so the run makes the updates of one that never tried (a fake capture on the CPU)."""
    import tensordict.nn

    monkeypatch.setattr(tensordict.nn, "CudaGraphModule", RefusedCapture)
    plain = Trainer(config("smoke", "cpu"))
    refused = Trainer(config("smoke", "cpu"))
    progress = {tr: to_actor_critic(tr) for tr in (plain, refused)}
    refused.update.capture = True  # as on a GPU
    with pytest.warns(UserWarning, match="capture failed"):
        for tr in (plain, refused):
            for _ in range(4):
                ac_iteration(tr, progress[tr])
    assert refused.update.graph_note.startswith("capture failed") and not refused.update.capture
    assert_same_parameters(plain, refused, exact=True)
