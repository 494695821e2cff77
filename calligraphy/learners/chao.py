"""Chao et al.'s GAN calligraphy robot (the paper's section 4.4 baseline) on the same robot and data.

A policy maps the stroke image to a categorical distribution per waypoint coordinate (804 outputs a
waypoint); its sampled waypoints are written by the robot; a WGAN discriminator trained on real versus
written strokes scores them; the policy follows the policy gradient with a baseline
(``losses.PolicyGradientLoss``).  There is no generator and no critic: the states are data set images,
and the run stops at ``algorithm.actor_critic.max_iterations`` (the terminal threshold of Eq. 8-10
watches a critic this method does not have).  Everything else (run folder, checkpoints, resume,
evaluation, write.py) is the paper's, so the baseline is measured exactly as the paper's method.  Its
iteration is one update (``ChaoUpdate``), a CUDA graph where the writer allows.
"""

from __future__ import annotations

import torch
from tensordict import TensorDict
from tensordict.nn import TensorDictModule

from calligraphy.learn import factory
from calligraphy.learn.capture import CapturedUpdate, cuda_graph_mode, discriminator_step, optimizer_step, read_back
from calligraphy.learners.paper import Trainer
from calligraphy.learners.pathwise import record_steps
from calligraphy.learners.progress import RunProgress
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

    def make_networks(self) -> tuple[dict, dict, dict, dict]:
        """The categorical policy and the WGAN discriminator, their losses and optimisers."""
        a, chao = self.cfg.algorithm, self.cfg.algorithm.chao
        if self.cfg.actor_init:
            raise ValueError("actor_init: the Chao baseline's categorical policy cannot start from another run's actor")
        if a.actor_critic.state != "dataset":
            raise ValueError("baseline_chao_gan has no generator: algorithm.actor_critic.state must be 'dataset'")
        nets = make_chao_networks(
            self.cfg.model, chao, self.n_classes, self.cfg.robot.n_waypoints, self.cfg.robot.resolution
        )
        nets = {k: v.to(self.device) for k, v in nets.items()}
        policy = nets["actor"]
        modules = {
            "discriminator": TensorDictModule(nets["discriminator"], in_keys=["image", "label"], out_keys=["score"]),
            "policy": TensorDictModule(
                PolicyLogits(policy), in_keys=["observation", "label"], out_keys=["policy_logits"]
            ),
        }
        losses = {
            "discriminator": WGANDiscriminatorLoss(modules["discriminator"], **factory.lipschitz_settings(a)),
            "actor": PolicyGradientLoss(
                modules["policy"], policy.coordinate_bins, baseline=chao.baseline, entropy_coef=chao.entropy_coef
            ),
        }
        capturable = self.ac_unsupported is None
        opt = {
            "discriminator": factory.make_adam(a, nets["discriminator"].parameters(), "discriminator", capturable),
            "actor": factory.make_adam(a, policy.parameters(), "actor", capturable),
        }
        return nets, modules, losses, opt

    def make_updates(self) -> tuple:
        return ChaoUpdate(self, self.ac_unsupported), None

    def ac_iteration_step(self, progress: RunProgress) -> bool:
        """Sample waypoints, write them, score them with D, a policy-gradient step, then D on real vs written."""
        s = self.update()
        if s["unreachable"] > 0 and self.env.writer.config.on_unreachable == "error":
            self.env.write(self.update.last_action)  # raises the checked writer's error that names the problem
        record_steps(progress, s, {"actor": 1, "discriminator": self.update.d_steps})
        progress.note(reward=s["reward"])
        return False


class ChaoUpdate:
    """One iteration of the baseline: Gumbel-max waypoints from the policy, the robot's writing, D's score
    as the reward, the policy-gradient step, then D's ``d_steps`` of Eq. 4 on real versus written strokes.
    The host draws the rows and D's real strokes from the run's generator in the eager order; the Gumbel
    noise and the gradient penalty draw from torch's generator on the device, as the eager steps did."""

    def __init__(self, learner, unsupported: str | None):
        t = self.t = learner
        self.d_steps = int(t.cfg.algorithm.chao.d_steps)
        self.run = CapturedUpdate(self.body, unsupported, t.device, cuda_graph_mode(t.cfg) == "true")
        self.last_action: torch.Tensor | None = None  # the last iteration's actions, for the writer's error message

    @property
    def graph_note(self) -> str:
        return self.run.graph_note

    def __call__(self) -> dict[str, float]:
        t, s = self.t, self.t.sampler
        idx = s.sample_index_host(t.batch)
        labels = s.labels_host[idx]
        d = {"index": idx.to(t.device), **{f"real{i}": s.index_of_class(labels) for i in range(self.d_steps)}}
        out = self.run(TensorDict(d, batch_size=[], device=t.device))
        self.last_action = out["action"]
        return read_back(out.exclude("action"))

    def body(self, td: TensorDict) -> TensorDict:
        t = self.t
        for name in ("actor", "discriminator"):
            t.opt[name].zero_grad(set_to_none=True)
        policy, idx = t.nets["actor"], td["index"]
        state, labels = t.sampler.images[idx], t.sampler.labels[idx]
        with torch.no_grad():
            index = gumbel_argmax(policy.logits(state, labels), policy.coordinate_bins)
            action = policy.to_action(index)
            written = t.env.write(action, check=False)
            reward = t.nets["discriminator"](written.image, labels)
        batch = TensorDict(
            {"observation": state, "label": labels, "action_index": index, ("next", "reward"): reward},
            batch_size=[t.batch],
        )
        out = t.losses["actor"](batch)
        finite = {"actor": torch.isfinite(optimizer_step(t.opt["actor"], out)).float()}
        values = {"actor": out.detach()}
        for i in range(self.d_steps):
            # the written strokes play the generator's part in Eq. 4, against real strokes of the same classes
            d_td = TensorDict(
                {"real": t.sampler.images[td[f"real{i}"]], "generated": written.image, "label": labels},
                batch_size=[t.batch],
            )
            discriminator_step(t.losses["discriminator"], t.opt["discriminator"], d_td, finite, values)
        stats = {"reward": reward.mean(), "unreachable": written.flagged.any().float()}
        return TensorDict({**values, **stats, "finite": finite, "action": action}, batch_size=[])
