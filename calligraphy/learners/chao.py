"""Chao et al.'s GAN calligraphy robot (the paper's section 4.4 baseline) on the same robot and data.

A policy maps the stroke image to a categorical distribution per waypoint coordinate (804 outputs a
waypoint); its sampled waypoints are written by the robot; a WGAN discriminator trained on real versus
written strokes scores them; the policy follows the policy gradient with a baseline
(``losses.PolicyGradientLoss``).  There is no generator and no critic: the states are data set images,
and the run stops at ``algorithm.actor_critic.max_iterations`` (the terminal threshold of Eq. 8-10
watches a critic this method does not have).  Everything else (run folder, checkpoints, resume,
evaluation, write.py) is the Trainer's, so the baseline is measured exactly as the paper's method.
"""

from __future__ import annotations

import torch
from tensordict import TensorDict
from tensordict.nn import TensorDictModule

from calligraphy.learn import factory
from calligraphy.learners.paper import Trainer
from calligraphy.nets.build import make_chao_networks
from calligraphy.nets.models import PolicyLogits
from losses import PolicyGradientLoss, WGANDiscriminatorLoss


def gumbel_argmax(logits: torch.Tensor, sizes: list[int]) -> torch.Tensor:
    """One sample per categorical (the chunks of ``sizes`` along the last dim) -> (N, len(sizes)) indices.
    Gumbel-max from the global torch generator, whose state the checkpoint keeps."""
    u = torch.rand_like(logits).clamp_(1e-10, 1.0 - 1e-7)
    return torch.stack([c.argmax(-1) for c in (logits - torch.log(-torch.log(u))).split(sizes, dim=-1)], dim=-1)


class ChaoGANTrainer(Trainer):
    needs_gan = False
    uses_discriminator = True
    paired = False

    def build_networks(self) -> None:
        a, chao = self.cfg.algorithm, self.cfg.algorithm.chao
        if self.cfg.actor_init:
            raise ValueError("actor_init: the Chao baseline's categorical policy cannot start from another run's actor")
        if a.actor_critic.state != "dataset":
            raise ValueError("baseline_chao_gan has no generator: algorithm.actor_critic.state must be 'dataset'")
        nets = make_chao_networks(
            self.cfg.model, chao, self.n_classes, self.cfg.robot.n_waypoints, self.cfg.robot.resolution
        )
        self.nets = {k: v.to(self.device) for k, v in nets.items()}
        policy = self.nets["actor"]
        self.modules = {
            "discriminator": TensorDictModule(
                self.nets["discriminator"], in_keys=["image", "label"], out_keys=["score"]
            ),
            "policy": TensorDictModule(
                PolicyLogits(policy), in_keys=["observation", "label"], out_keys=["policy_logits"]
            ),
        }
        self.losses = {
            "discriminator": WGANDiscriminatorLoss(self.modules["discriminator"], **factory.lipschitz_settings(a)),
            "actor": PolicyGradientLoss(
                self.modules["policy"], policy.coordinate_bins, baseline=chao.baseline, entropy_coef=chao.entropy_coef
            ),
        }
        self.opt = {
            "discriminator": factory.make_adam(a, self.nets["discriminator"].parameters(), "discriminator"),
            "actor": factory.make_adam(a, policy.parameters(), "actor"),
        }

    def ac_iteration_step(self) -> bool:
        """Sample waypoints, write them, score them with D, a policy-gradient step, then D on real vs written."""
        chao = self.cfg.algorithm.chao
        policy = self.nets["actor"]
        state, labels = self.sampler.sample_real(self.batch)
        td = self.env.reset(
            TensorDict({"observation": state, "label": labels}, batch_size=[self.batch], device=self.device)
        )
        with torch.no_grad():
            index = gumbel_argmax(policy.logits(state, labels), policy.coordinate_bins)
        td["action_index"], td["action"] = index, policy.to_action(index)
        td = self.env.step(td)
        written = td["next", "written"]
        td["next", "reward"] = self.score(written, labels)
        self.step("actor", self.losses["actor"](td))
        for _ in range(chao.d_steps):
            # the written strokes play the generator's part in Eq. 4, against real strokes of the same classes
            d_td = TensorDict(
                {"real": self.sampler.real_of_class(labels), "generated": written, "label": labels},
                batch_size=[self.batch],
            )
            self.step("discriminator", self.losses["discriminator"](d_td))
        self.ac_iteration += 1
        self.metrics["train/reward"] = float(td["next", "reward"].mean())
        return False
