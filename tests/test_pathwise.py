"""The learners that use the writer's gradient: their losses (gradients only where they belong, in
the manner of the other loss tests) and tiny runs of each on the CPU."""

import numpy as np
import pytest
import torch
from hydra import compose, initialize_config_dir
from tensordict import TensorDict
from tensordict.nn import TensorDictModule
from test_training import FAST, ROOT
from torch import nn

from calligraphy.config.values import make_writer_config
from calligraphy.data.from_config import make_dataset
from calligraphy.eval.fidelity import fidelity
from calligraphy.learners.progress import RunProgress
from calligraphy.learners.registry import make_trainer
from calligraphy.nets.models import Actor, Discriminator
from calligraphy.run.loop import run as run_loop
from losses import BehaviourCloningLoss, PathwiseLoss, WGANDiscriminatorLoss

B, K = 6, 3


def config(experiment, *overrides):
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        return compose(
            "config", overrides=[f"+experiment={experiment}", "budget=smoke", "device=cpu", *FAST, *overrides]
        )


class ToyWriter(nn.Module):
    """A fixed differentiable map action -> image, standing in for the robot (no parameters)."""

    def __init__(self):
        super().__init__()
        self.register_buffer("w", torch.randn(18, 1024, generator=torch.Generator().manual_seed(0)))

    def forward(self, action):
        return torch.sigmoid(action @ self.w).reshape(-1, 1, 32, 32)


def nets():
    torch.manual_seed(0)
    d = Discriminator((4, 8), 16, n_classes=K, embed_dim=4)
    a = Actor(d.trunk, 18, 16, n_classes=K, embed_dim=4)
    return d, a, TensorDictModule(a, ["observation", "label"], ["action"])


def batch():
    g = torch.Generator().manual_seed(1)
    return TensorDict(
        {
            "observation": torch.rand(B, 1, 32, 32, generator=g),
            "label": torch.randint(0, K, (B,), generator=g),
            "real": (torch.rand(B, 1, 32, 32, generator=g) > 0.7).float(),
            "generated": torch.rand(B, 1, 32, 32, generator=g),
            "target_action": torch.rand(B, 18, generator=g),
        },
        batch_size=[B],
    )


def test_pathwise_loss_trains_the_actor_alone_and_d_trains_only_d():
    d, a, actor = nets()
    writer = TensorDictModule(ToyWriter(), ["action"], ["written"])
    reward = TensorDictModule(d, ["written", "label"], ["reward"])
    loss = PathwiseLoss(actor, writer, reward)
    assert set(loss.in_keys) == {"observation", "label"}  # the writer's and reward's inputs are made inside
    td = batch()
    out = loss(td)
    out["loss_actor"].backward()
    assert all(p.grad is not None for p in list(a.fc1.parameters()) + list(a.fc2.parameters()))
    assert all(p.grad is None for n, p in d.named_parameters() if not n.startswith("trunk."))
    assert all(p.grad is None for p in d.trunk.parameters())  # the actor reads the shared trunk, gradient stopped
    assert out["written"].shape == (B, 1, 32, 32) and not out["written"].requires_grad
    # D's own loss on that writing (Eq. 7) reaches D and not the actor
    a.zero_grad(set_to_none=True)
    td["written"] = out["written"]
    WGANDiscriminatorLoss(TensorDictModule(d, ["image", "label"], ["score"]), mix_lambda=0.05)(td)[
        "loss_discriminator"
    ].backward()
    assert all(p.grad is not None for p in d.fc1.parameters()) and all(
        p.grad is None for p in list(a.fc1.parameters()) + list(a.fc2.parameters())
    )


def test_pathwise_loss_follows_the_rewards_gradient():
    """One step of the actor on -reward raises the reward (the writer's gradient is the true one)."""
    d, a, actor = nets()
    loss = PathwiseLoss(
        actor,
        TensorDictModule(ToyWriter(), ["action"], ["written"]),
        TensorDictModule(d, ["written", "label"], ["reward"]),
    )
    td = batch()
    before = loss(td)["reward"]
    opt = torch.optim.SGD([p for n, p in a.named_parameters() if not n.startswith("trunk.")], lr=1e-2)
    loss(td)["loss_actor"].backward()
    opt.step()
    assert loss(td)["reward"] > before


def test_behaviour_cloning_loss_reaches_the_actor_only():
    d, a, actor = nets()
    td = batch()
    out = BehaviourCloningLoss(actor)(td)
    out["loss_actor"].backward()
    assert all(p.grad is not None for p in a.fc2.parameters()) and all(p.grad is None for p in d.fc1.parameters())
    td["target_action"] = a(td["observation"], td["label"]).detach()
    assert BehaviourCloningLoss(actor)(td)["loss_actor"] < 1e-12


def _fidelity(trainer, actor, test):
    policy = lambda x, y: actor(x.to(trainer.device), y.to(trainer.device))  # noqa: E731
    return fidelity(policy, test, make_writer_config(trainer.cfg.robot))["all"]["iou"]


def test_tiny_pathwise_fidelity_run_improves_on_its_start(tmp_path):
    trainer = make_trainer(config("pathwise_fidelity", "algorithm.actor_critic.max_iterations=40"))
    test = make_dataset(trainer.cfg.data, "test")
    start = _fidelity(trainer, trainer.nets["actor"], test)
    summary = run_loop(trainer, RunProgress(), tmp_path, show_progress=False)
    assert summary["counts"]["actor"] == 40 and "critic" not in trainer.nets and "critic" not in trainer.opt
    assert summary["cuda_graph"] == "CUDA graphs need a CUDA device"
    assert _fidelity(trainer, trainer.nets["actor"], test) > start + 0.1


def test_tiny_pathwise_discriminator_run_trains_d_on_the_writing(tmp_path):
    trainer = make_trainer(config("pathwise", "algorithm.actor_critic.max_iterations=6"))
    progress = RunProgress()
    summary = run_loop(trainer, progress, tmp_path, show_progress=False)
    pre = trainer.cfg.algorithm.gan.pretrain_iterations
    assert summary["counts"]["actor"] == 6 and summary["counts"]["discriminator"] == pre + 6
    assert progress.metrics["train/loss_discriminator"] == progress.metrics["train/loss_discriminator"]  # finite


@pytest.mark.parametrize("experiment", ["pathwise", "pathwise_pair"])
def test_d_sees_each_real_stroke_under_its_own_class(tmp_path, experiment):
    """Eq. 7 on the robot's writing is conditional: a row's real stroke, G(z) and written stroke are all
    judged under that row's label, so each real stroke must be one of the label's class."""
    trainer = make_trainer(config(experiment, "algorithm.gan.pretrain_iterations=1"))
    seen, loss = [], trainer.losses["discriminator_mixed"]
    trainer.losses["discriminator_mixed"] = lambda td: seen.append(td.clone()) or loss(td)
    trainer.ac_iteration_step(RunProgress(phase="actor_critic"))  # an iteration's D steps on the robot's writing
    images, labels = trainer.sampler.images, trainer.sampler.labels
    for row in seen:
        real = row["real"][:, :1]  # a paired D's real pair is (x, x)
        match = (real.flatten(1)[:, None] == images.flatten(1)[None]).all(-1)  # (batch, data set)
        assert match.any(1).all() and all(bool((labels[m] == y).any()) for m, y in zip(match, row["label"]))
    assert len(seen) == trainer.cfg.algorithm.pathwise.d_steps and len(set(seen[0]["label"].tolist())) > 1


def test_tiny_fidelity_and_discriminator_run_trains_both(tmp_path):
    """pathwise_fidelity_adversarial: the reward is the fidelity plus w x D's score, and D trains on the writing."""
    trainer = make_trainer(
        config(
            "pathwise_fidelity_adversarial",
            "algorithm.gan.pretrain_iterations=3",
            "algorithm.actor_critic.max_iterations=4",
        )
    )
    reward = trainer.losses["actor"].reward_network.module
    assert type(reward).__name__ == "FidelityAndScore" and reward.weight == 0.02
    td = trainer.sample_states()
    td["chamfer_weight"] = torch.full((trainer.batch,), 0.5)
    fid = trainer.losses["actor"](td)["reward"]
    reward.weight = 0.0  # the same batch with D's weight off is the fidelity reward alone
    assert trainer.losses["actor"](td)["reward"] != fid
    reward.weight = 0.02
    progress = RunProgress()
    summary = run_loop(trainer, progress, tmp_path, show_progress=False)
    assert summary["counts"]["actor"] == 4 and summary["counts"]["discriminator"] == 3 + 4
    assert progress.metrics["train/reward"] == progress.metrics["train/reward"]  # finite


def test_tiny_supervised_run_clones_the_fitted_waypoints(tmp_path, monkeypatch):
    monkeypatch.setenv("CALLIGRAPHY_CACHE", str(tmp_path / "cache"))
    trainer = make_trainer(config("supervised", "algorithm.actor_critic.max_iterations=60", "algorithm.fit.steps=15"))
    assert list((tmp_path / "cache").glob("fitted_*.pt"))  # the fitted training split is cached
    first = trainer.losses["actor"](
        TensorDict(
            {"observation": trainer.sampler.images, "label": trainer.sampler.labels, "target_action": trainer.fitted},
            batch_size=[len(trainer.sampler.images)],
        )
    )
    summary = run_loop(trainer, RunProgress(), tmp_path, show_progress=False)
    assert summary["gan_cuda_graph"] is None and summary["counts"] == {"actor": 60}
    last = trainer.losses["actor"](
        TensorDict(
            {"observation": trainer.sampler.images, "label": trainer.sampler.labels, "target_action": trainer.fitted},
            batch_size=[len(trainer.sampler.images)],
        )
    )
    assert float(last["loss_actor"]) < 0.7 * float(first["loss_actor"])


def test_actor_init_warm_starts_the_papers_actor_critic(tmp_path):
    donor = make_trainer(config("pathwise_fidelity", "algorithm.actor_critic.max_iterations=5"))
    run_loop(donor, RunProgress(), tmp_path / "donor", show_progress=False)
    trainer = make_trainer(
        config("smoke", f"actor_init={tmp_path / 'donor'}", "algorithm.actor_critic.max_iterations=3")
    )
    assert trainer.nets["actor"].trunk is not trainer.nets["discriminator"].trunk
    for k, v in donor.nets["actor"].state_dict().items():
        assert torch.equal(trainer.nets["actor"].state_dict()[k], v), k
    progress = RunProgress()
    run_loop(
        trainer, progress, tmp_path / "warm", show_progress=False
    )  # GAN pre-training moves D's trunk, not the warm-started actor's
    start = progress.actor_at_start
    assert all(torch.equal(start[k], v) for k, v in donor.nets["actor"].state_dict().items())
    with pytest.raises(ValueError, match="actor_init"):
        make_trainer(config("smoke", f"actor_init={tmp_path / 'nowhere'}"))


def test_augmented_and_self_written_states_are_strokes():
    from calligraphy.data import StrokeDataset
    from calligraphy.learners.varied_states import VariedStates, augment_strokes, random_strokes
    from envs import RobotWriter

    images = StrokeDataset(split="train", max_per_class=40).images[:32]
    u = torch.rand(32, 5, generator=torch.Generator().manual_seed(0))
    a = augment_strokes(images, u)
    assert torch.equal(a, augment_strokes(images, u.clone())) and a.shape == images.shape
    assert set(a.unique().tolist()) <= {0.0, 1.0} and (a.flatten(1).sum(1) >= 6).all() and not torch.equal(a, images)
    actions = random_strokes(16, 6, torch.Generator().manual_seed(1))
    assert actions.shape == (16, 18) and actions.min() >= 0 and actions.max() <= 1
    varied = VariedStates(RobotWriter(), augment=True, self_written=16, margin=0.125, skeleton_width=64)
    made = varied.make(images, varied.draw(32, torch.Generator().manual_seed(1)))
    states = made["observation"]
    assert states.shape == (32, 1, 32, 32) and (states.flatten(1).sum(1) > 0).all()
    assert made["skeleton_points"].shape == (32, 64, 2) and made["skeleton_settled"].all()
    # cropped as the data set is: the ink reaches within the margin of two opposite sides
    ys, xs = torch.nonzero(states[0, 0], as_tuple=True)
    assert max(int(ys.max() - ys.min()), int(xs.max() - xs.min())) >= 20


@pytest.mark.parametrize("side", [16, 40, 64, 128])
def test_the_batched_crop_is_the_data_sets_crop(side, device):
    """envs.batch_crop (torch, the states' device) gives the pixels of fit_to_square + resize_binary (OpenCV):
    reductions (side > 32) and enlargements (16), boxes of every shape, an empty image."""
    from envs.batch_crop import crop_to_square
    from envs.preprocess import fit_to_square, resize_binary

    gen = torch.Generator().manual_seed(side)
    images = torch.zeros(60, 1, side, side)
    for i in range(1, 60):
        h, w = torch.randint(1, side + 1, (2,), generator=gen).tolist()
        y, x = (
            torch.randint(0, side - h + 1, (1,), generator=gen).item(),
            torch.randint(0, side - w + 1, (1,), generator=gen).item(),
        )
        images[i, 0, y : y + h, x : x + w] = (torch.rand(h, w, generator=gen) < 0.6).float()
    host = [
        resize_binary(fit_to_square(im, 0.125), 32) if im.any() else np.zeros((32, 32), np.float32)
        for im in images[:, 0].numpy()
    ]
    assert np.array_equal(crop_to_square(images.to(device), 0.125, 32)[:, 0].cpu().numpy(), np.stack(host))


def test_eval_folder_reports_a_runs_fidelity_on_strokes_from_elsewhere(tiny_run, capsys):
    import json

    from calligraphy.eval.__main__ import main as eval_main

    folder = ROOT / "tests" / "data" / "procedural_strokes"
    assert eval_main([str(tiny_run), "--folder", str(folder), "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)["fidelity"]
    assert set(rows) == {"j", "l", "h", "s", "e", "k", "all"} and rows["all"]["n"] == 60
    assert all(0 <= r["iou"] <= 1 for r in rows.values())


@pytest.mark.skipif(not torch.cuda.is_available(), reason="no CUDA device")
def test_cuda_graph_of_the_varied_states_iteration_makes_the_uncaptured_updates():
    """best's iteration (its states varied, written, cropped, thinned and measured inside the graph) as a
    CUDA graph trains the actor as the same iteration run op by op does."""

    def trainer(*extra):
        with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
            cfg = compose(
                "config",
                overrides=["+experiment=pathwise_fidelity_mixed", "budget=smoke", "device=cuda", *FAST, *extra],
            )
        return make_trainer(cfg)

    eager, graphed = trainer("algorithm.cuda_graph=false"), trainer()
    rewards = {}
    for t in (eager, graphed):
        rewards[t] = [t.update(t.chamfer_weight(i + 1))["actor/reward"] for i in range(6)]
    assert graphed.update.graph_note == "captured" and eager.update.graph_note == "algorithm.cuda_graph=false"
    assert rewards[graphed] == pytest.approx(rewards[eager], rel=1e-3, abs=1e-4)
    for k, v in eager.nets["actor"].state_dict().items():
        torch.testing.assert_close(graphed.nets["actor"].state_dict()[k], v, rtol=1e-3, atol=5e-3, msg=k)


def test_draws_made_ahead_leave_the_stream_as_it_was_and_a_resumed_run_exact():
    """best's update draws the next iteration's states while the device runs this one: iterating with them
    given back after every step trains the same actor, and a run saved after 3 and resumed ends where the
    uninterrupted run of 5 ends (the checkpoint holds the generator from before the draws made ahead)."""
    from calligraphy.run.state import restore, state_of

    def steps(trainer, progress, n, rewind=False):
        for _ in range(n):
            trainer.ac_iteration_step(progress)
            progress.ac_done()
            if rewind:
                trainer.rewind_draws()
        return trainer

    def fresh():
        t = make_trainer(config("pathwise_fidelity_mixed"))
        p = RunProgress()
        p.start_actor_critic(t.nets["actor"].state_dict())
        return t, p

    ahead = steps(*fresh(), 5)
    assert ahead.update.ahead is not None
    given_back = steps(*fresh(), 5, rewind=True)
    part, p = fresh()
    state = state_of(steps(part, p, 3), p)
    resumed, _ = fresh()
    resumed = steps(resumed, restore(resumed, state), 2)
    # two identical runs in one process differ by float summation order (up to 1.4e-6: the first run's kernels
    # are picked anew); a run on other draws moves the weights by 1e-3
    for k, v in ahead.nets["actor"].state_dict().items():
        torch.testing.assert_close(given_back.nets["actor"].state_dict()[k], v, rtol=1e-4, atol=2e-5, msg=k)
        torch.testing.assert_close(resumed.nets["actor"].state_dict()[k], v, rtol=1e-4, atol=2e-5, msg=k)
