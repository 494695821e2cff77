"""The GAN pre-training update (calligraphy/learn/gan_update.py) makes Algorithm 1's lines 2-10, captured or not.

On the CPU it is compared, parameter by parameter, with the iteration written out one loss and one
optimiser step at a time (``reference_gan_iteration``, the loop the update replaced), for the
paper's conditional D, the paired D with its mismatched pairs, GAN-CLS's class mismatches and weight
clipping.  On CUDA the captured update is compared with the same function run uncaptured.
"""

import pytest
import torch
from tensordict import TensorDict
from test_update import CUDA, RefusedCapture, assert_same_parameters, config

from calligraphy.learners.paper import Trainer
from calligraphy.learners.progress import NonFiniteLossError, RunProgress


def reference_gan_iteration(tr: Trainer, p: RunProgress) -> None:
    """Lines 2-10 of Algorithm 1: D once, then G twice, each a loss, a backward and an Adam step."""
    g = tr.cfg.algorithm.gan
    for _ in range(g.d_steps):
        real, labels = tr.sampler.sample_real(tr.batch)
        td = TensorDict(
            {"real": tr.sampler.real_pairs(real), "generated": tr.sampler.fakes(labels), "label": labels},
            batch_size=[tr.batch],
        )
        tr.eager_step("discriminator", tr.losses["discriminator"](td), p)
    for _ in range(g.g_steps):
        labels = tr.sampler.sample_labels(tr.batch)
        td = TensorDict({"noise": tr.sampler.noise_batch(tr.batch), "label": labels}, batch_size=[tr.batch])
        tr.eager_step("generator", tr.losses["generator"](td), p)
    p.gan_done()


def gan_iteration(tr: Trainer, p: RunProgress) -> None:
    """One GAN iteration as the loop makes it."""
    tr.gan_iteration_step(p)
    p.gan_done()


CASES = [
    ("paper", ()),
    ("conditional_reward", ()),  # paired D: (G(z), G(z)) fakes and mismatched real pairs
    ("paper", ("algorithm.gan.class_mismatch_fraction=0.25", "algorithm.gan.d_steps=2")),
    ("paper", ("algorithm.gan.lipschitz=weight_clipping",)),
]


@pytest.mark.parametrize("experiment, extra", CASES)
def test_gan_update_makes_algorithm_1s_gan_steps(tmp_path, experiment, extra):
    reference = Trainer(config(experiment, "cpu", *extra))
    trainer = Trainer(config(experiment, "cpu", *extra))
    ref, mine = RunProgress(), RunProgress()
    for tr, iteration, p in ((reference, reference_gan_iteration, ref), (trainer, gan_iteration, mine)):
        torch.manual_seed(0)  # the gradient penalty draws from torch's generator
        for _ in range(3):
            iteration(tr, p)
    assert trainer.gan_update.graph_note == "CUDA graphs need a CUDA device"
    assert mine.counts == ref.counts and mine.counts["generator"] == 3 * trainer.cfg.algorithm.gan.g_steps
    assert_same_parameters(reference, trainer, exact=True)
    assert torch.equal(trainer.sampler.rng.get_state(), reference.sampler.rng.get_state())  # the same draws, no more
    assert set(mine.metrics) == set(ref.metrics)
    for k, v in ref.metrics.items():
        assert mine.metrics[k] == pytest.approx(v, rel=1e-5, abs=1e-6), k


def test_gan_nan_guard_names_the_network_and_the_iteration(tmp_path):
    trainer = Trainer(config("smoke", "cpu"))
    real = trainer.losses["generator"].forward

    def poisoned(td):
        out = real(td)
        out["loss_generator"] = out["loss_generator"] * float("nan")
        return out

    p = RunProgress()
    gan_iteration(trainer, p)
    trainer.losses["generator"].forward = poisoned
    with pytest.raises(NonFiniteLossError, match="generator loss became nan at gan iteration 2"):
        gan_iteration(trainer, p)
    assert p.gan_iteration == 1


def test_a_refused_gan_capture_falls_back_to_the_uncaptured_update(tmp_path, monkeypatch):
    """A capture the driver refuses (a fake capture on the CPU) warns, and the same draws run uncaptured."""
    import tensordict.nn

    monkeypatch.setattr(tensordict.nn, "CudaGraphModule", RefusedCapture)
    plain = Trainer(config("paper", "cpu"))
    refused = Trainer(config("paper", "cpu"))
    refused.gan_update.run.capture = True  # as on a GPU
    with pytest.warns(UserWarning, match="capture failed"):
        for tr in (plain, refused):
            torch.manual_seed(0)
            p = RunProgress()
            for _ in range(4):
                gan_iteration(tr, p)
    assert refused.gan_update.graph_note.startswith("capture failed") and not refused.gan_update.capture
    assert_same_parameters(plain, refused, exact=True)


@CUDA
@pytest.mark.parametrize("experiment, extra", CASES)
def test_captured_gan_update_makes_the_uncaptured_updates(tmp_path, experiment, extra):
    eager = Trainer(config(experiment, "cuda", "algorithm.cuda_graph=false", *extra))
    graphed = Trainer(config(experiment, "cuda", *extra))
    progress = {eager: RunProgress(), graphed: RunProgress()}
    for tr in (eager, graphed):
        torch.manual_seed(0)
        for _ in range(6):
            gan_iteration(tr, progress[tr])
    assert graphed.gan_update.graph_note == "captured" and eager.gan_update.graph_note == "algorithm.cuda_graph=false"
    assert progress[graphed].counts == progress[eager].counts
    assert_same_parameters(eager, graphed, exact=False)
    for k in ("train/loss_discriminator", "train/loss_generator"):
        assert progress[graphed].metrics[k] == pytest.approx(progress[eager].metrics[k], rel=1e-3, abs=1e-4), k
