"""Chao et al.'s baseline: the categorical policy (804 outputs a waypoint) and its policy-gradient loss."""

import pytest
import torch
from tensordict import TensorDict
from tensordict.nn import TensorDictModule

from calligraphy.learners.chao import gumbel_argmax
from calligraphy.nets.models import CategoricalWaypointPolicy, Discriminator, PolicyLogits
from losses import PolicyGradientLoss
from losses.policy_gradient import leave_one_out_mean

B, K = 8, 3


def test_policy_has_804_outputs_per_waypoint_by_default():
    p = CategoricalWaypointPolicy(n_classes=K)
    assert p.outputs_per_waypoint == 804 and p.fc2.out_features == 6 * 804
    a = p(torch.rand(B, 1, 32, 32), torch.randint(0, K, (B,)))
    assert a.shape == (B, 18) and a.min() > 0 and a.max() < 1  # bin centres inside [0, 1]


def _loss(baseline="batch_mean", entropy_coef=0.0):
    torch.manual_seed(0)
    policy = CategoricalWaypointPolicy(
        bins=(5, 5, 2), n_waypoints=2, channels=(4, 8), hidden=16, n_classes=K, embed_dim=4
    )
    module = TensorDictModule(PolicyLogits(policy), ["observation", "label"], ["policy_logits"])
    return policy, PolicyGradientLoss(module, policy.coordinate_bins, baseline=baseline, entropy_coef=entropy_coef)


def _data(policy):
    torch.manual_seed(1)
    obs, label = torch.rand(B, 1, 32, 32), torch.randint(0, K, (B,))
    index = gumbel_argmax(policy.logits(obs, label).detach(), policy.coordinate_bins)
    return TensorDict(
        {"observation": obs, "label": label, "action_index": index, ("next", "reward"): torch.randn(B, 1)}, [B]
    )


def test_loss_grads_only_the_policy():
    policy, loss = _loss(entropy_coef=0.01)
    other = Discriminator(
        (4, 8), 16, n_classes=K, embed_dim=4
    )  # Chao's D scores the reward; the loss must not touch it
    td = _data(policy)
    td["next", "reward"] = other(td["observation"], td["label"])  # a reward with a graph behind it
    out = loss(td)
    assert {"loss_policy", "loss_entropy"} <= set(out.keys())
    sum(v for k, v in out.items() if k.startswith("loss_")).backward()
    assert all(p.grad is not None for p in policy.parameters())
    assert all(p.grad is None for p in other.parameters())


def test_renamed_keys_give_the_same_loss():
    """Data and network keys renamed (the policy reads ``obs``/``cls`` and writes nested logits):
    the same loss and gradients as with the default keys, and every in_key is needed."""
    policy, loss = _loss(entropy_coef=0.01)
    renamed = PolicyGradientLoss(
        TensorDictModule(PolicyLogits(policy), ["obs", "cls"], [("pi", "logits")]),
        policy.coordinate_bins,
        entropy_coef=0.01,
    )
    renamed.set_keys(action_index="bins", reward="r", logits=("pi", "logits"))
    td = _data(policy)
    td_renamed = TensorDict(
        {"obs": td["observation"], "cls": td["label"], "bins": td["action_index"], "r": td["next", "reward"]}, [B]
    )
    assert set(renamed.in_keys) == {"obs", "cls", "bins", "r"}
    outs, grads = [], []
    for lo, t in ((loss, td), (renamed, td_renamed)):
        policy.zero_grad(set_to_none=True)
        out = lo(t)
        (out["loss_policy"] + out["loss_entropy"]).backward()
        outs.append(out)
        grads.append([p.grad.clone() for p in policy.parameters()])
    assert torch.equal(outs[0]["loss_policy"], outs[1]["loss_policy"]) and torch.equal(
        outs[0]["loss_entropy"], outs[1]["loss_entropy"]
    )
    assert all(torch.equal(a, b) for a, b in zip(*grads))
    for key in renamed.in_keys:
        with pytest.raises(KeyError, match="PolicyGradientLoss needs"):
            renamed(td_renamed.exclude(key))


def test_bad_index_shape_is_named():
    policy, loss = _loss()
    td = _data(policy)
    td["action_index"] = td["action_index"][:, :3]
    with pytest.raises(ValueError, match="action_index"):
        loss(td)


def test_leave_one_out_mean():
    r = torch.tensor([1.0, 2.0, 6.0])
    assert torch.allclose(leave_one_out_mean(r), torch.tensor([4.0, 3.5, 1.5]))


def test_baseline_reduces_variance_on_a_bandit_and_keeps_the_mean():
    """A 4-armed bandit whose rewards sit on a large offset: plain REINFORCE's gradient estimate
    swings with the offset, the leave-one-out baseline's does not; both estimate the same gradient."""
    torch.manual_seed(0)
    arm_reward = torch.tensor([10.0, 10.5, 11.0, 10.2])
    logits = torch.nn.Parameter(torch.zeros(4))

    class Bandit(torch.nn.Module):
        def __init__(self):
            super().__init__()
            self.logits = logits

        def forward(self, observation):
            return self.logits.expand(observation.shape[0], 4)

    module = TensorDictModule(Bandit(), ["observation"], ["policy_logits"])
    grads = {}
    for baseline in ("none", "batch_mean"):
        loss, g = PolicyGradientLoss(module, [4], baseline=baseline), []
        gen = torch.Generator().manual_seed(3)
        for _ in range(400):
            index = torch.multinomial(torch.full((4,), 0.25), 16, replacement=True, generator=gen)
            td = TensorDict(
                {
                    "observation": torch.zeros(16, 1),
                    "action_index": index[:, None],
                    ("next", "reward"): arm_reward[index, None],
                },
                [16],
            )
            logits.grad = None
            loss(td)["loss_policy"].backward()
            g.append(logits.grad.clone())
        grads[baseline] = torch.stack(g)
    var = {k: float(v.var(0).sum()) for k, v in grads.items()}
    assert var["batch_mean"] < 0.05 * var["none"], var
    true = -(0.25 * (arm_reward - arm_reward.mean()))  # d(-E[r])/d logits at uniform: -p (r - E r)
    assert torch.allclose(grads["batch_mean"].mean(0), true, atol=0.05)
    assert torch.allclose(grads["none"].mean(0), true, atol=0.6)
