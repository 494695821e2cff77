"""Behaviour cloning: L = mean ||A(s) - a*||^2, the actor regressed on given target actions a*
(e.g. waypoints fitted to each training image).  A reference learner: it needs the targets."""

from __future__ import annotations

from dataclasses import dataclass

from tensordict import TensorDict, TensorDictBase, TensorDictParams
from tensordict.nn import TensorDictModule
from tensordict.utils import NestedKey
from torchrl.objectives import LossModule

from losses.utils import convert_without_target, detached_metadata, require_in_keys


class BehaviourCloningLoss(LossModule):
    @dataclass
    class _AcceptedKeys:
        action: NestedKey = "action"
        target_action: NestedKey = "target_action"

    default_keys = _AcceptedKeys
    tensor_keys: _AcceptedKeys
    actor_network: TensorDictModule
    actor_network_params: TensorDictParams
    out_keys = ["loss_actor", "action_error"]

    def __init__(self, actor_network: TensorDictModule):
        super().__init__()
        convert_without_target(self, actor_network, "actor_network")

    @property
    def in_keys(self):
        return [*self.actor_network.in_keys, self.tensor_keys.target_action]

    def forward(self, tensordict: TensorDictBase) -> TensorDict:
        require_in_keys(self, tensordict)
        td = tensordict.select(*self.actor_network.in_keys, strict=False).detach()
        with self.actor_network_params.to_module(self.actor_network):
            action = self.actor_network(td).get(self.tensor_keys.action)
        target = tensordict.get(self.tensor_keys.target_action).detach()
        err = (action - target).pow(2)
        return TensorDict(
            {"loss_actor": err.mean(), **detached_metadata(action_error=err.sum(-1).sqrt().mean())}, batch_size=[]
        )
