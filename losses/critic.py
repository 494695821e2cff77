"""The critic's reward regression (Eq. 5): L_C = mean (y - C(s, a))^2, y the discriminator's score.

The task is single-step (section 3.3), so there is no Bellman target: the critic predicts the reward
itself.  With gamma = 0 and done = True this is exactly DDPG's value loss (tests check it).
"""

from __future__ import annotations

from dataclasses import dataclass

from tensordict import TensorDict, TensorDictBase, TensorDictParams
from tensordict.nn import TensorDictModule
from tensordict.utils import NestedKey
from torchrl.objectives import LossModule

from losses.utils import convert_without_target, detached_metadata, require_in_keys


class RewardRegressionLoss(LossModule):
    @dataclass
    class _AcceptedKeys:
        reward: NestedKey = ("next", "reward")
        state_action_value: NestedKey = "state_action_value"

    default_keys = _AcceptedKeys
    tensor_keys: _AcceptedKeys
    critic_network: TensorDictModule
    critic_network_params: TensorDictParams
    out_keys = ["loss_critic", "pred_value", "target_value"]

    def __init__(self, critic_network: TensorDictModule):
        super().__init__()
        convert_without_target(self, critic_network, "critic_network")

    @property
    def in_keys(self):
        return [*self.critic_network.in_keys, self.tensor_keys.reward]

    def forward(self, tensordict: TensorDictBase) -> TensorDict:
        require_in_keys(self, tensordict)
        td = tensordict.select(*self.critic_network.in_keys, strict=False).detach()  # the actor is not trained here
        with self.critic_network_params.to_module(self.critic_network):
            pred = self.critic_network(td).get(self.tensor_keys.state_action_value)
        target = tensordict.get(self.tensor_keys.reward).detach().reshape(pred.shape)
        loss = ((pred - target) ** 2).mean()
        return TensorDict(
            {"loss_critic": loss, **detached_metadata(pred_value=pred.mean(), target_value=target.mean())},
            batch_size=[],
        )
