"""Loss tests in the manner of TorchRL's own: tiny networks, gradients only on the loss's own network."""

import pytest
import torch
from tensordict import TensorDict
from tensordict.nn import TensorDictModule
from torchrl.objectives import DDPGLoss, ValueEstimators

from calligraphy.models import Actor, Critic, Discriminator, Generator
from losses import DeterministicPolicyGradientLoss, RewardRegressionLoss, WGANDiscriminatorLoss, WGANGeneratorLoss

B, K = 6, 3


def nets():
    torch.manual_seed(0)
    g = Generator(16, (8, 4), n_classes=K, embed_dim=4)
    d = Discriminator((4, 8), 16, n_classes=K, embed_dim=4)
    a = Actor(d.trunk, 18, 16, n_classes=K, embed_dim=4)
    c = Critic(1024, 18, 16, n_classes=K, embed_dim=4)
    mods = {
        "g": TensorDictModule(g, ["noise", "label"], ["generated"]),
        "d": TensorDictModule(d, ["image", "label"], ["score"]),
        "a": TensorDictModule(a, ["observation", "label"], ["action"]),
        "c": TensorDictModule(c, ["observation", "action", "label"], ["state_action_value"]),
    }
    return {"g": g, "d": d, "a": a, "c": c}, mods


def data():
    torch.manual_seed(1)
    return TensorDict(
        {
            "real": (torch.rand(B, 1, 32, 32) > 0.7).float(),
            "generated": torch.rand(B, 1, 32, 32),
            "written": (torch.rand(B, 1, 32, 32) > 0.8).float(),
            "noise": torch.randn(B, 16),
            "label": torch.randint(0, K, (B,)),
            "observation": torch.rand(B, 1, 32, 32),
            "action": torch.rand(B, 18),
            ("next", "reward"): torch.randn(B, 1),
            ("next", "done"): torch.ones(B, 1, dtype=torch.bool),
            ("next", "terminated"): torch.ones(B, 1, dtype=torch.bool),
            ("next", "observation"): torch.rand(B, 1, 32, 32),
            ("next", "label"): torch.randint(0, K, (B,)),
        },
        batch_size=[B],
    )


def backward(out):
    sum(v for k, v in out.items() if k.startswith("loss_")).backward()


def has_grad(module):
    """Per parameter: did the backward pass reach it?  (A reached parameter may still get an exact
    zero, e.g. the discriminator's output bias, which cancels in D(fake) - D(real).)"""
    return [p.grad is not None for p in module.parameters()]


def nonzero_grad(module):
    return [p.grad is not None and bool(p.grad.abs().sum() > 0) for p in module.parameters()]


@pytest.mark.parametrize("mix", [None, 0.05])
def test_discriminator_loss_grads_only_discriminator(mix):
    n, m = nets()
    out = WGANDiscriminatorLoss(m["d"], mix_lambda=mix)(data())
    assert {"loss_discriminator", "loss_gradient_penalty"} <= set(out.keys())
    assert not out["wasserstein"].requires_grad  # metadata is detached
    backward(out)
    assert all(has_grad(n["d"])) and sum(nonzero_grad(n["d"])) >= len(nonzero_grad(n["d"])) - 2
    assert not any(has_grad(n["g"])) and not any(has_grad(n["c"]))


def test_generator_loss_grads_only_generator():
    n, m = nets()
    td = data()
    out = WGANGeneratorLoss(m["g"], m["d"])(td)
    backward(out)
    assert all(has_grad(n["g"]))
    assert not any(has_grad(n["d"]))
    assert td["generated"].shape == (B, 1, 32, 32)


def test_critic_loss_grads_only_critic():
    n, m = nets()
    backward(RewardRegressionLoss(m["c"])(data()))
    assert all(has_grad(n["c"]))
    assert not any(has_grad(n["a"])) and not any(has_grad(n["d"]))


def test_actor_loss_grads_only_actor_head():
    n, m = nets()
    backward(DeterministicPolicyGradientLoss(m["a"], m["c"])(data()))
    assert has_grad(n["a"].fc1)[0] and has_grad(n["a"].fc2)[0]
    assert not any(has_grad(n["c"]))
    assert not any(has_grad(n["d"]))  # the shared convolutions are read, not trained


def test_actor_can_train_the_trunk_when_asked():
    n, m = nets()
    n["a"].train_trunk = True
    backward(DeterministicPolicyGradientLoss(m["a"], m["c"])(data()))
    assert all(has_grad(n["d"].trunk))


def test_eq7_mixes_generated_and_written_scores():
    class MeanD(torch.nn.Module):  # D(x) = mean ink: scores are known in closed form
        def forward(self, image, label):
            return image.flatten(1).mean(1, keepdim=True)

    d = TensorDictModule(MeanD(), ["image", "label"], ["score"])
    td = data()
    lam = 0.05
    out = WGANDiscriminatorLoss(d, mix_lambda=lam, lipschitz="weight_clipping")(td)
    m = lambda k: td[k].flatten(1).mean()  # noqa: E731
    expect = lam * m("generated") + (1 - lam) * m("written") - m("real")
    assert torch.allclose(out["loss_discriminator"], expect)
    eq4 = WGANDiscriminatorLoss(d, lipschitz="weight_clipping")(td)
    assert torch.allclose(eq4["loss_discriminator"], m("generated") - m("real"))
    assert torch.allclose(WGANDiscriminatorLoss(d, mix_lambda=1.0, lipschitz="weight_clipping")(td)["loss_discriminator"], eq4["loss_discriminator"])


def test_weight_clipping():
    n, m = nets()
    loss = WGANDiscriminatorLoss(m["d"], lipschitz="weight_clipping", clip_value=0.01)
    assert "loss_gradient_penalty" not in loss(data()).keys()
    loss.clip_weights()
    assert all(p.abs().max() <= 0.01 for p in n["d"].parameters())
    with pytest.raises(ValueError, match="unknown Lipschitz"):
        WGANDiscriminatorLoss(m["d"], lipschitz="spectral")


def test_critic_loss_matches_ddpg_value_loss_with_gamma_zero():
    n, m = nets()
    td = data()
    ddpg = DDPGLoss(m["a"], m["c"])
    ddpg.make_value_estimator(ValueEstimators.TD0, gamma=0.0)
    ours = RewardRegressionLoss(m["c"])(td.clone())
    theirs = ddpg(td.clone())
    assert torch.allclose(ours["loss_critic"], theirs["loss_value"], rtol=1e-5, atol=1e-6)


def test_keys_can_be_renamed():
    n, m = nets()
    td = data()
    td["score"] = td["next", "reward"]
    critic = RewardRegressionLoss(m["c"])
    critic.set_keys(reward="score")
    assert "score" in critic.in_keys
    ref = RewardRegressionLoss(m["c"])(td)["loss_critic"]
    td["next", "reward"] = torch.zeros(B, 1)  # the renamed loss must not read the old key
    assert torch.allclose(critic(td)["loss_critic"], ref)
    disc = WGANDiscriminatorLoss(m["d"], lipschitz="weight_clipping")
    disc.set_keys(real="pixels", generated="fake")
    td2 = TensorDict({"pixels": td["real"], "fake": td["generated"], "label": td["label"]}, [B])
    assert torch.allclose(disc(td2)["loss_discriminator"], WGANDiscriminatorLoss(m["d"], lipschitz="weight_clipping")(td)["loss_discriminator"])
    gen = WGANGeneratorLoss(m["g"], m["d"])
    gen.set_keys(noise="z")
    out = gen(TensorDict({"z": td["noise"], "label": td["label"]}, [B]))
    assert torch.isfinite(out["loss_generator"])
