"""Chao et al.'s policy gradient with a baseline (section 4.4): REINFORCE on categorical waypoints.

The policy network (a TensorDictModule: ``(observation, label) -> policy_logits``) gives, for each of
the 3i action coordinates, the logits of its bins; the action taken is one bin per coordinate
(``action_index``).  The loss is

    L = -mean_n (r_n - b_n) * sum_j log pi(a_nj | s_n)   (- entropy_coef * mean entropy)

with b the baseline: ``batch_mean`` (default) is the leave-one-out mean of the other rewards in the
batch, which keeps the estimate unbiased (b_n does not depend on a_n) and needs no state, so a
resumed run is the same run; ``none`` is plain REINFORCE.  The reward is a number from outside
(Chao's discriminator); nothing here knows what produced it.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from tensordict import TensorDict, TensorDictBase, TensorDictParams
from tensordict.nn import TensorDictModule
from tensordict.utils import NestedKey
from torchrl.objectives import LossModule

from losses.utils import convert_without_target, detached_metadata, require_in_keys

BASELINES = ("batch_mean", "none")


def leave_one_out_mean(reward: torch.Tensor) -> torch.Tensor:
    n = reward.numel()
    if n < 2:
        raise ValueError("the batch_mean baseline needs a batch of at least 2")
    return (reward.sum() - reward) / (n - 1)


class PolicyGradientLoss(LossModule):
    @dataclass
    class _AcceptedKeys:
        action_index: NestedKey = "action_index"
        reward: NestedKey = ("next", "reward")
        logits: NestedKey = "policy_logits"

    default_keys = _AcceptedKeys
    tensor_keys: _AcceptedKeys
    policy_network: TensorDictModule
    policy_network_params: TensorDictParams
    out_keys = ["loss_policy", "loss_entropy", "advantage_abs", "log_prob", "entropy", "baseline"]

    def __init__(
        self,
        policy_network: TensorDictModule,
        coordinate_bins: list[int],
        *,
        baseline: str = "batch_mean",
        entropy_coef: float = 0.0,
    ):
        super().__init__()
        if baseline not in BASELINES:
            raise ValueError(f"unknown baseline {baseline!r}; expected one of {BASELINES}")
        self.coordinate_bins = [int(b) for b in coordinate_bins]
        self.baseline, self.entropy_coef = baseline, float(entropy_coef)
        convert_without_target(self, policy_network, "policy_network")

    @property
    def in_keys(self):
        return [*self.policy_network.in_keys, self.tensor_keys.action_index, self.tensor_keys.reward]

    def forward(self, tensordict: TensorDictBase) -> TensorDict:
        require_in_keys(self, tensordict)
        td = tensordict.select(*self.policy_network.in_keys, strict=False).detach()
        with self.policy_network_params.to_module(self.policy_network):
            logits = self.policy_network(td).get(self.tensor_keys.logits)
        index = tensordict.get(self.tensor_keys.action_index).long()
        reward = tensordict.get(self.tensor_keys.reward).detach().reshape(-1).float()
        if index.shape != (*logits.shape[:-1], len(self.coordinate_bins)):
            raise ValueError(
                f"action_index has shape {tuple(index.shape)}; expected (N, {len(self.coordinate_bins)}) bin indices"
            )
        log_p, entropy = [], []
        for j, chunk in enumerate(logits.split(self.coordinate_bins, dim=-1)):
            lp = chunk.log_softmax(-1)
            log_p.append(lp.gather(-1, index[..., j : j + 1]).squeeze(-1))
            entropy.append(-(lp.exp() * lp).sum(-1))
        log_prob, entropy = torch.stack(log_p, -1).sum(-1), torch.stack(entropy, -1).sum(-1)
        b = leave_one_out_mean(reward) if self.baseline == "batch_mean" else torch.zeros_like(reward)
        advantage = reward - b
        out = {
            "loss_policy": -(advantage * log_prob).mean(),
            **detached_metadata(
                advantage_abs=advantage.abs().mean(),
                log_prob=log_prob.mean(),
                entropy=entropy.mean(),
                baseline=b.mean(),
            ),
        }
        if self.entropy_coef > 0:
            out["loss_entropy"] = -self.entropy_coef * entropy.mean()
        return TensorDict(out, batch_size=[])
