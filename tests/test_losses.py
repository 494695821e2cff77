"""Loss tests in the manner of TorchRL's own: tiny networks, gradients only on the loss's own network."""

import pytest
import torch
from tensordict import TensorDict
from tensordict.nn import TensorDictModule
from torchrl.objectives import DDPGLoss, ValueEstimators

from calligraphy.nets.models import Actor, ActorWithLogits, Critic, Discriminator, Generator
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
    assert torch.allclose(
        WGANDiscriminatorLoss(d, mix_lambda=1.0, lipschitz="weight_clipping")(td)["loss_discriminator"],
        eq4["loss_discriminator"],
    )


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


def rename(td, names: dict) -> TensorDict:
    """``td`` with each key ``old`` moved to ``names[old]``; no old key is left to be read by mistake."""
    out = td.clone()
    for old, new in names.items():
        out.set(new, out.pop(old))
    assert not set(names) & set(out.keys(True, True))
    return out


def all_losses(out):
    return {k: v for k, v in out.items() if k.startswith("loss_")}


def run_both(make_default, make_renamed, names, *, seed=2):
    """The same loss, once with the default keys and once with renamed keys on renamed data; the
    networks are the same objects, so losses and gradients must agree exactly."""
    results = []
    for make, td in ((make_default, data()), (make_renamed, rename(data(), names))):
        loss, params = make()
        for p in params:
            p.grad = None
        torch.manual_seed(seed)  # the gradient penalty's interpolation draws
        out = loss(td)
        backward(out)
        results.append((all_losses(out), [p.grad.clone() if p.grad is not None else None for p in params], td))
    (out_a, grads_a, _), (out_b, grads_b, td_b) = results
    assert out_a.keys() == out_b.keys() and out_a
    for k in out_a:
        assert torch.equal(out_a[k], out_b[k]), k
    for ga, gb in zip(grads_a, grads_b):
        assert (ga is None and gb is None) or torch.equal(ga, gb)
    return td_b


@pytest.mark.parametrize("mix", [None, 0.05])
def test_discriminator_loss_honours_renamed_keys_end_to_end(mix):
    n, m = nets()
    d_renamed = TensorDictModule(n["d"], [("d", "x"), "cls"], ["critique"])  # the network's own keys renamed too

    def renamed():
        loss = WGANDiscriminatorLoss(d_renamed, mix_lambda=mix)
        loss.set_keys(
            real="pixels",
            generated=("fake", "images"),
            written="robot",
            label="cls",
            image=("d", "x"),
            score="critique",
        )
        return loss, list(n["d"].parameters())

    run_both(
        lambda: (WGANDiscriminatorLoss(m["d"], mix_lambda=mix), list(n["d"].parameters())),
        renamed,
        {"real": "pixels", "generated": ("fake", "images"), "written": "robot", "label": "cls"},
    )


def test_generator_loss_honours_renamed_keys_end_to_end():
    n, m = nets()
    g_renamed = TensorDictModule(n["g"], ["z", "cls"], [("g", "out")])
    d_renamed = TensorDictModule(n["d"], ["x", "cls"], ["critique"])

    def renamed():
        loss = WGANGeneratorLoss(g_renamed, d_renamed)
        loss.set_keys(noise="z", label="cls", generated=("g", "out"), image="x", score="critique")
        return loss, list(n["g"].parameters())

    td = run_both(
        lambda: (WGANGeneratorLoss(m["g"], m["d"]), list(n["g"].parameters())),
        renamed,
        {"noise": "z", "label": "cls", "generated": "old_generated"},
    )
    assert td["g", "out"].shape == (B, 1, 32, 32) and not td["g", "out"].requires_grad


def test_critic_loss_honours_renamed_keys_end_to_end():
    n, m = nets()
    c_renamed = TensorDictModule(n["c"], ["obs", "act", "cls"], ["q"])

    def renamed():
        loss = RewardRegressionLoss(c_renamed)
        loss.set_keys(reward=("next", "r"), state_action_value="q")
        return loss, list(n["c"].parameters())

    run_both(
        lambda: (RewardRegressionLoss(m["c"]), list(n["c"].parameters())),
        renamed,
        {"observation": "obs", "action": "act", "label": "cls", ("next", "reward"): ("next", "r")},
    )


def test_actor_loss_honours_renamed_keys_end_to_end():
    """With inverted gradients the action the critic reads carries a gradient hook: a loss that wrote
    it under the default key would leave the renamed critic reading the plain action, and the
    actor's gradients would differ."""
    n, m = nets()
    with_logits = ActorWithLogits(n["a"])
    options = {"logits_penalty": 0.1, "invert_gradients": True}
    a_default = TensorDictModule(with_logits, ["observation", "label"], ["action", "action_logits"])
    a_renamed = TensorDictModule(with_logits, ["obs", "cls"], ["act", ("a", "logits")])
    c_renamed = TensorDictModule(n["c"], ["obs", "act", "cls"], ["q"])
    actor_params = [*n["a"].fc1.parameters(), *n["a"].fc2.parameters()]

    def renamed():
        loss = DeterministicPolicyGradientLoss(a_renamed, c_renamed, **options)
        loss.set_keys(action="act", action_logits=("a", "logits"), state_action_value="q")
        return loss, actor_params

    out = DeterministicPolicyGradientLoss(a_default, m["c"], **options)(data())
    assert "loss_logits_penalty" in out.keys()
    run_both(
        lambda: (DeterministicPolicyGradientLoss(a_default, m["c"], **options), actor_params),
        renamed,
        {"observation": "obs", "label": "cls"},
    )


class CriticWithBias(torch.nn.Module):
    """A critic that reads a key the actor neither reads nor writes."""

    def __init__(self, critic):
        super().__init__()
        self.critic = critic

    def forward(self, observation, action, label, bias):
        return self.critic(observation, action, label) + bias


def in_keys_cases():
    n, m = nets()
    biased = TensorDictModule(
        CriticWithBias(n["c"]), ["observation", "action", "label", "bias"], ["state_action_value"]
    )
    return {
        "discriminator": WGANDiscriminatorLoss(m["d"]),
        "discriminator_mixed": WGANDiscriminatorLoss(m["d"], mix_lambda=0.05),
        "generator": WGANGeneratorLoss(m["g"], m["d"]),
        "critic": RewardRegressionLoss(m["c"]),
        "actor": DeterministicPolicyGradientLoss(m["a"], m["c"]),
        "actor_biased_critic": DeterministicPolicyGradientLoss(m["a"], biased),
    }


@pytest.mark.parametrize("name", list(in_keys_cases()))
def test_in_keys_are_complete(name):
    """A loss given only its ``in_keys`` gives the same loss as on the full TensorDict, and each of
    them is needed (the actor's include what its critic reads beyond the actor's own keys)."""
    loss = in_keys_cases()[name]
    td = data()
    td["bias"] = torch.randn(B, 1)
    if name == "actor_biased_critic":
        assert loss.in_keys == ["observation", "label", "bias"]
    torch.manual_seed(2)
    full = all_losses(loss(td.clone()))
    torch.manual_seed(2)
    only = all_losses(loss(td.select(*loss.in_keys)))
    assert all(torch.equal(full[k], only[k]) for k in full)
    for key in loss.in_keys:
        with pytest.raises(KeyError):
            loss(td.select(*loss.in_keys).exclude(key))


def test_no_target_parameters_declared_or_created():
    """The task is single-step: no loss bootstraps, so none keeps (or announces) target networks."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # TorchRL's warning on an undeclared name would fail here
        cases = in_keys_cases()
    for loss in cases.values():
        assert not [a for a in type(loss).__annotations__ if a.startswith("target_")]
        assert not [name for name, _ in loss.named_parameters() if "target" in name]


def test_unconditional_wgan_losses_read_no_label():
    """conditional=False: the losses neither need nor pass a label (a D and a G that read none)."""
    torch.manual_seed(0)
    g = Generator(16, (8, 4), n_classes=0, embed_dim=4)
    d = Discriminator((4, 8), 16, n_classes=0, embed_dim=4)
    dm, gm = TensorDictModule(d, ["image"], ["score"]), TensorDictModule(g, ["noise"], ["generated"])
    d_loss = WGANDiscriminatorLoss(dm, conditional=False)
    g_loss = WGANGeneratorLoss(gm, dm, conditional=False)
    assert "label" not in d_loss.in_keys and "label" not in g_loss.in_keys
    td = data().exclude("label")
    backward(d_loss(td))
    assert all(has_grad(d)) and not any(has_grad(g))
    d.zero_grad(set_to_none=True)
    backward(g_loss(td))
    assert any(has_grad(g)) and not any(has_grad(d))
