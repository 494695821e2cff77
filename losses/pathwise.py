"""The pathwise actor loss: L_A = -mean R(W(A(s)), s), the reward's exact gradient through a
differentiable writer W, in place of a critic that has to learn W from samples (Eq. 5-6).

Three TensorDictModules: the actor (``observation``, ``label`` -> ``action``), the writer (``action``
-> ``written`` and whatever else the reward reads; it has no parameters to train) and the reward
(``written``, ... -> ``reward``), e.g. the discriminator's score or a fidelity to the state.  The
reward's parameters are detached, so the gradient reaches the actor alone (a discriminator reward
trains D elsewhere, on its own loss).  Nothing here knows what the writer is.
"""

from __future__ import annotations

from dataclasses import dataclass

from tensordict import TensorDict, TensorDictBase, TensorDictParams
from tensordict.nn import TensorDictModule
from tensordict.utils import NestedKey
from torchrl.objectives import LossModule

from losses.utils import convert_without_target, detached_metadata, require_in_keys


class PathwiseLoss(LossModule):
    @dataclass
    class _AcceptedKeys:
        reward: NestedKey = "reward"
        written: NestedKey = "written"
        action_logits: NestedKey = "action_logits"

    default_keys = _AcceptedKeys
    tensor_keys: _AcceptedKeys
    actor_network: TensorDictModule
    actor_network_params: TensorDictParams
    reward_network: TensorDictModule
    reward_network_params: TensorDictParams
    out_keys = ["loss_actor", "reward", "written"]

    def __init__(
        self,
        actor_network: TensorDictModule,
        writer_network: TensorDictModule,
        reward_network: TensorDictModule,
        *,
        logits_penalty: float = 0.0,
    ):
        super().__init__()
        self.logits_penalty = float(logits_penalty)
        self.writer_network = writer_network
        convert_without_target(self, actor_network, "actor_network")
        convert_without_target(self, reward_network, "reward_network")

    @property
    def in_keys(self):
        produced = set(self.actor_network.out_keys) | set(self.writer_network.out_keys)
        keys = [*self.actor_network.in_keys]
        for k in [*self.writer_network.in_keys, *self.reward_network.in_keys]:
            if k not in produced and k not in keys:
                keys.append(k)
        return keys

    def forward(self, tensordict: TensorDictBase) -> TensorDict:
        require_in_keys(self, tensordict)
        td = tensordict.select(*self.in_keys, strict=False).detach()
        with self.actor_network_params.to_module(self.actor_network):
            td = self.actor_network(td)
        td = self.writer_network(td)
        with self.reward_network_params.detach().to_module(self.reward_network):
            td = self.reward_network(td)
        reward = td.get(self.tensor_keys.reward)
        # the written strokes too (detached): a discriminator reward trains D on them next
        out = {
            "loss_actor": -reward.mean(),
            **detached_metadata(reward=reward.mean(), written=td.get(self.tensor_keys.written)),
        }
        if self.logits_penalty > 0:
            out["loss_logits_penalty"] = self.logits_penalty * td.get(self.tensor_keys.action_logits).pow(2).mean()
        return TensorDict(out, batch_size=[])
