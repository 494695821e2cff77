"""The actor's deterministic policy gradient (Eq. 6): L_A = -mean C(s, A(s)).

The critic's parameters are detached, so the gradient reaches the actor alone (through the action).
Optionally ``loss_logits_penalty`` = w * mean(logits^2) on the actor's pre-squashing outputs (key
``action_logits``): a bounded actor whose outputs saturate gets no gradient back, and the penalty
keeps it off the bounds (w = 0, the paper, disables it).
Optionally ``invert_gradients`` (Hausknecht & Stone 2016, not in the paper): the critic's action gradient
reaches the logits without the sigmoid's derivative, scaled by the room left towards the bound it
pushes to (1 - a up, a down), so a saturated actor can still move back when the reward changes.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from tensordict import TensorDict, TensorDictBase, TensorDictParams
from tensordict.nn import TensorDictModule
from tensordict.utils import NestedKey
from torchrl.objectives import LossModule

from .utils import detached_metadata


class DeterministicPolicyGradientLoss(LossModule):
    @dataclass
    class _AcceptedKeys:
        state_action_value: NestedKey = "state_action_value"
        action_logits: NestedKey = "action_logits"

    default_keys = _AcceptedKeys
    tensor_keys: _AcceptedKeys
    actor_network: TensorDictModule
    actor_network_params: TensorDictParams
    target_actor_network_params: TensorDictParams
    critic_network: TensorDictModule
    critic_network_params: TensorDictParams
    target_critic_network_params: TensorDictParams
    out_keys = ["loss_actor", "pred_value"]

    def __init__(self, actor_network: TensorDictModule, critic_network: TensorDictModule, *, logits_penalty: float = 0.0, invert_gradients: bool = False):
        super().__init__()
        self.logits_penalty, self.invert_gradients = float(logits_penalty), bool(invert_gradients)
        self.convert_to_functional(actor_network, "actor_network", create_target_params=False)
        self.convert_to_functional(critic_network, "critic_network", create_target_params=False)

    @property
    def in_keys(self):
        return list(self.actor_network.in_keys)

    def forward(self, tensordict: TensorDictBase) -> TensorDict:
        td = tensordict.select(*self.actor_network.in_keys, *self.critic_network.in_keys, strict=False).detach()
        with self.actor_network_params.to_module(self.actor_network):
            td = self.actor_network(td)
        if self.invert_gradients:
            logits = td.get(self.tensor_keys.action_logits)
            a = torch.sigmoid(logits).detach()
            action = a + (logits - logits.detach())  # the value of a, the gradient straight to the logits
            # descent moves a by -g: g < 0 raises a (room 1 - a), g > 0 lowers it (room a)
            action.register_hook(lambda g: torch.where(g < 0, g * (1 - a), g * a))
            td.set("action", action)
        with self.critic_network_params.detach().to_module(self.critic_network):
            value = self.critic_network(td).get(self.tensor_keys.state_action_value)
        out = {"loss_actor": -value.mean(), **detached_metadata(pred_value=value.mean())}
        if self.logits_penalty > 0:
            out["loss_logits_penalty"] = self.logits_penalty * td.get(self.tensor_keys.action_logits).pow(2).mean()
        return TensorDict(out, batch_size=[])
