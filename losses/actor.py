"""The actor's deterministic policy gradient (Eq. 6): L_A = -mean C(s, A(s)).

The critic's parameters are detached, so the gradient reaches the actor alone (through the action).
Optionally ``loss_logits_penalty`` = w * mean(logits^2) on the actor's pre-squashing outputs (key
``action_logits``): a bounded actor whose outputs saturate gets no gradient back, and the penalty
keeps it off the bounds (w = 0, the paper, disables it).
Optionally ``invert_gradients`` (Hausknecht & Stone 2016, not in the paper): the critic's action gradient
reaches the logits without the sigmoid's derivative, scaled by the room left towards the bound it
pushes to (1 - a up, a down), so a saturated actor can still move back when the reward changes.

Keys, all renameable with ``set_keys``: the actor network writes ``action`` and ``action_logits``,
the critic network reads ``action`` and writes ``state_action_value``; what else the two networks
read (the state) comes from the input TensorDict, as their ``in_keys`` say.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from tensordict import TensorDict, TensorDictBase, TensorDictParams
from tensordict.nn import TensorDictModule
from tensordict.utils import NestedKey
from torchrl.objectives import LossModule

from losses.utils import convert_without_target, detached_metadata, require_in_keys, without


class DeterministicPolicyGradientLoss(LossModule):
    @dataclass
    class _AcceptedKeys:
        """The actor network's outputs ``action`` and ``action_logits`` (its pre-squashing values);
        the critic network's input ``action`` and output ``state_action_value``."""

        action: NestedKey = "action"
        action_logits: NestedKey = "action_logits"
        state_action_value: NestedKey = "state_action_value"

    default_keys = _AcceptedKeys
    tensor_keys: _AcceptedKeys
    actor_network: TensorDictModule
    actor_network_params: TensorDictParams
    critic_network: TensorDictModule
    critic_network_params: TensorDictParams
    out_keys = ["loss_actor", "pred_value"]

    def __init__(
        self,
        actor_network: TensorDictModule,
        critic_network: TensorDictModule,
        *,
        logits_penalty: float = 0.0,
        invert_gradients: bool = False,
    ):
        super().__init__()
        self.logits_penalty, self.invert_gradients = float(logits_penalty), bool(invert_gradients)
        convert_without_target(self, actor_network, "actor_network")
        convert_without_target(self, critic_network, "critic_network")

    @property
    def in_keys(self):
        """The actor's inputs and whatever the critic reads that the actor does not write (as DDPG's)."""
        actor_keys = list(self.actor_network.in_keys)
        return actor_keys + without(self.critic_network.in_keys, actor_keys + list(self.actor_network.out_keys))

    def forward(self, tensordict: TensorDictBase) -> TensorDict:
        require_in_keys(self, tensordict)
        k = self.tensor_keys
        td = tensordict.select(*self.in_keys, strict=False).detach()
        with self.actor_network_params.to_module(self.actor_network):
            td = self.actor_network(td)
        if self.invert_gradients:
            logits = td.get(k.action_logits)
            a = torch.sigmoid(logits).detach()
            action = a + (logits - logits.detach())  # the value of a, the gradient straight to the logits
            # descent moves a by -g: g < 0 raises a (room 1 - a), g > 0 lowers it (room a)
            action.register_hook(lambda g: torch.where(g < 0, g * (1 - a), g * a))
            td.set(k.action, action)
        with self.critic_network_params.detach().to_module(self.critic_network):
            value = self.critic_network(td).get(k.state_action_value)
        out = {"loss_actor": -value.mean(), **detached_metadata(pred_value=value.mean())}
        if self.logits_penalty > 0:
            out["loss_logits_penalty"] = self.logits_penalty * td.get(k.action_logits).pow(2).mean()
        return TensorDict(out, batch_size=[])
