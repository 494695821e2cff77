"""Learners that use the writer's gradient (``algorithm=pathwise``, ``algorithm=supervised``).

``pathwise``: the paper's actor, trained by back-propagating a reward through the differentiable
writer (``envs``: spline, IK, Warp FK, Warp brush) instead of through a critic that regresses the
reward (Eq. 5-6).  Rewards (``algorithm.pathwise.reward``):

* ``discriminator``: the paper's D(written | label).  Actor + robot are the generator of a GAN: every
  iteration D takes ``d_steps`` of Eq. 7 (real strokes against G(z) and the robot's writing), then
  the actor a step up D's score of what it writes, as a WGAN generator steps;
* ``pair``: the paired discriminator D(state, written) of ``conditional_reward``, trained the same way;
* ``fidelity``: how close the written stroke is to the state (soft IoU and chamfer terms, the
  fitter's own loss, ``calligraphy.fit.objective``); no discriminator, unless
  ``discriminator_weight`` > 0 adds that weight of D(written | label) to it (D then trains on the
  robot's writing as for ``discriminator``): the paper's reward kept from collapsing by the stroke shown.

``supervised``: behaviour cloning, the actor regressed on the fitted waypoints of the training split
(``calligraphy.fit.cache.fitted_waypoints``): a reference that uses labels the paper's method never has.

Everything else (the run folder, GAN pre-training where a discriminator is used, checkpoints and
resume, evaluation, write.py) is the paper's, so these runs are measured exactly as the paper's.  Each
iteration is one update (calligraphy/learners/pathwise_update.py), a CUDA graph where the writer allows.
"""

from __future__ import annotations

import torch
from tensordict import TensorDict
from tensordict.nn import TensorDictModule
from torch import nn

from calligraphy.config.values import make_writer_config, plain
from calligraphy.fit import FitConfig
from calligraphy.fit.cache import fitted_waypoints
from calligraphy.fit.objective import fidelity_loss
from calligraphy.learn import factory
from calligraphy.learn.gan_update import GANUpdate
from calligraphy.learners.paper import Trainer, make_paper_networks, warm_start_actor
from calligraphy.learners.pathwise_update import PathwiseUpdate, SupervisedUpdate
from calligraphy.learners.progress import RunProgress
from calligraphy.learners.varied_states import SKELETON_HEADROOM, TARGETS, VariedStates, stroke_targets
from calligraphy.nets.models import pair
from losses import BehaviourCloningLoss, PathwiseLoss

REWARDS = ("discriminator", "pair", "fidelity")


class WriterModule(nn.Module):
    """action -> the robot's writing, differentiable: the binarised image with the soft ink's gradient
    (straight-through, what a discriminator trained on binary strokes should see), or the soft ink."""

    def __init__(self, writer, straight_through: bool):
        super().__init__()
        self.writer, self.straight_through = writer, straight_through

    def forward(self, action: torch.Tensor):
        w = self.writer.write(action, check=False)
        written = w.ink + ((w.ink >= 0.5).to(w.ink.dtype) - w.ink).detach() if self.straight_through else w.ink
        return written, w.ink, w.tip


class FidelityReward(nn.Module):
    """-fidelity_loss(written ink, state): the fitter's objective as a reward (no parameters), its chamfer
    terms weighted by the iteration's ``chamfer_weight`` (B,) while ``use_chamfer`` has them on."""

    def __init__(self):
        super().__init__()
        self.chamfer = True

    def use_chamfer(self, on: bool) -> None:
        """The chamfer terms on or off (the schedule ends them at ``chamfer_until``): a CUDA graph each."""
        self.chamfer = on

    def forward(self, ink, tip, target, distance, skel_pts, skel_mask, chamfer_weight):
        weight = chamfer_weight if self.chamfer else 0.0
        return -fidelity_loss(ink, tip, target, distance, skel_pts, skel_mask, weight)


class FidelityAndScore(nn.Module):
    """The fidelity reward plus ``weight`` x D(written | label): the stroke shown keeps ink on the page
    and the shape, D asks that it look like a real stroke of its class."""

    def __init__(self, fidelity: FidelityReward, discriminator: nn.Module, weight: float):
        super().__init__()
        self.fidelity, self.discriminator, self.weight = fidelity, discriminator, weight

    def forward(self, ink, tip, target, distance, skel_pts, skel_mask, chamfer_weight, written, label):
        fidelity = self.fidelity(ink, tip, target, distance, skel_pts, skel_mask, chamfer_weight)
        return fidelity + self.weight * self.discriminator(written, label).reshape(-1)


class PairedScore(nn.Module):
    """D(state, written | label) for the paired discriminator."""

    def __init__(self, discriminator: nn.Module):
        super().__init__()
        self.discriminator = discriminator

    def forward(self, written, state, label):
        return self.discriminator(pair(state, written), label)


class PathwiseTrainer(Trainer):
    """The actor trained through the writer; a discriminator (if any) trained on the robot's writing."""

    varied: VariedStates | None = None  # the fidelity reward's varied states (make_networks), where it has them

    @property
    def reward_kind(self) -> str:
        kind = self.cfg.algorithm.pathwise.reward
        if kind not in REWARDS:
            raise ValueError(f"unknown algorithm.pathwise.reward {kind!r}; expected one of {REWARDS}")
        return kind

    @property
    def paired(self) -> bool:
        return self.reward_kind == "pair"

    @property
    def uses_discriminator(self) -> bool:
        return self.reward_kind in ("discriminator", "pair") or self.discriminator_weight > 0

    @property
    def discriminator_weight(self) -> float:
        """The weight of D's score beside the fidelity reward (0 for the other rewards: D is their reward)."""
        return float(self.cfg.algorithm.pathwise.discriminator_weight) if self.reward_kind == "fidelity" else 0.0

    def make_networks(self) -> tuple[dict, dict, dict, dict]:
        """The paper's networks but the critic (the writer's gradient replaces it), the GAN's losses and
        the pathwise loss of the actor through the writer."""
        a = self.cfg.algorithm
        nets = make_paper_networks(self.cfg, self.n_classes, self.action_dim, self.paired, self.device, critic=False)
        if self.cfg.actor_init:
            warm_start_actor(nets["actor"], self.cfg.actor_init, self.device)
        modules = factory.as_modules(nets, paired=self.paired)
        opt = factory.make_optimizers(
            a, nets, capturable=self.ac_unsupported is None, gan_capturable=self.gan_unsupported is None
        )
        p = a.pathwise
        writer = TensorDictModule(
            WriterModule(self.env.writer, bool(p.straight_through)),
            in_keys=["action"],
            out_keys=["written", "ink", "tip"],
        )
        losses = factory.make_losses(a, modules)
        losses["actor"] = PathwiseLoss(
            modules["actor"], writer, self.make_reward(nets), logits_penalty=float(a.actor_critic.logits_penalty)
        )
        self.varied = self.make_varied_states()
        return nets, modules, losses, opt

    def make_reward(self, nets: dict) -> TensorDictModule:
        """The reward the actor climbs: fidelity (with D's score where weighted), D(state, written) or D(written)."""
        if self.reward_kind == "fidelity":
            self.fidelity_reward = FidelityReward()
            self.target_parts = self.fidelity_targets()
            keys = [
                "ink",
                "tip",
                "observation",
                "target_distance",
                "skeleton_points",
                "skeleton_mask",
                "chamfer_weight",
            ]
            if self.discriminator_weight > 0:
                both = FidelityAndScore(self.fidelity_reward, nets["discriminator"], self.discriminator_weight)
                return TensorDictModule(both, in_keys=[*keys, "written", "label"], out_keys=["reward"])
            return TensorDictModule(self.fidelity_reward, in_keys=keys, out_keys=["reward"])
        if self.paired:
            score = PairedScore(nets["discriminator"])
            return TensorDictModule(score, in_keys=["written", "observation", "label"], out_keys=["reward"])
        return TensorDictModule(nets["discriminator"], in_keys=["written", "label"], out_keys=["reward"])

    def fidelity_targets(self) -> dict[str, torch.Tensor]:
        """The training strokes' distance transforms and skeletons, once (the fidelity reward's targets)."""
        if self.cfg.algorithm.actor_critic.state != "dataset":
            raise ValueError(
                "algorithm.pathwise.reward=fidelity needs data set states (algorithm.actor_critic.state=dataset)"
            )
        parts = stroke_targets(self.train_ds.images.to(self.device))  # once, where the run trains
        if not bool(parts["skeleton_settled"].all()):
            raise RuntimeError("a training stroke's skeleton had not settled after the thinning's fixed iterations")
        return {k: parts[k] for k in TARGETS}

    def make_varied_states(self) -> VariedStates | None:
        """The fidelity reward's varied states, where augmented or self-written (None: the data's as they are)."""
        p = self.cfg.algorithm.pathwise
        k = int(round(p.self_written_fraction * self.batch))
        if self.reward_kind != "fidelity" or not (p.augment or k):
            return None
        # one width for every batch's skeletons (a captured update replays one shape): the data's longest, with headroom
        width = SKELETON_HEADROOM * self.target_parts["skeleton_points"].shape[1]
        return VariedStates(self.env.writer, bool(p.augment), k, float(self.cfg.data.margin), width)

    def make_updates(self) -> tuple:
        return PathwiseUpdate(self, self.ac_unsupported), GANUpdate(self, self.gan_unsupported)

    def rewind_draws(self) -> None:
        if isinstance(self.update, PathwiseUpdate):  # the supervised update draws nothing ahead
            self.update.rewind_draws()

    # ---- the states of an iteration ------------------------------------------------------------------
    def state_draws(self) -> tuple[dict, torch.Tensor]:
        """The states' random draws (rows, G's noise, the variations' and self-written strokes' draws), in
        the eager order, and their labels on the host."""
        s = self.sampler
        idx = s.sample_index_host(self.batch)
        labels, d = s.labels_host[idx], {"index": idx}  # on the host: moved with the other draws
        if self.reward_kind != "fidelity":
            if not s.from_dataset:
                d["z"] = s.noise_batch(self.batch)
            return d, labels
        if self.varied is not None:
            d.update(self.varied.draw(self.batch, s.rng))
        return d, labels

    def states_of(self, td: TensorDict) -> TensorDict:
        """The batch of states (and the fidelity reward's targets) ``state_draws`` drew, on the device."""
        s, idx = self.sampler, td["index"]
        rows = {"label": s.labels[idx]}
        if self.varied is not None:  # varied strokes and their targets, made on the device from the draws
            rows.update(self.varied.make(s.images[idx], td))
        elif "z" in td.keys():
            with torch.no_grad():
                rows["observation"] = s.generator(td["z"], rows["label"])
        else:
            rows["observation"] = s.images[idx]
            if self.reward_kind == "fidelity":
                rows.update({k: v[idx] for k, v in self.target_parts.items()})
        return TensorDict(rows, batch_size=[self.batch])

    def sample_states(self) -> TensorDict:
        """A batch of this learner's states, drawn as an iteration draws them."""
        d, _ = self.state_draws()
        return self.states_of(TensorDict(d, batch_size=[], device=self.device))

    def chamfer_weight(self, t: int) -> float | None:
        """The fidelity reward's chamfer weight at iteration ``t``, decaying to 0 by ``chamfer_until`` (None: no fidelity reward)."""
        if self.reward_kind != "fidelity":
            return None
        p = self.cfg.algorithm.pathwise
        frac = t / max(int(self.cfg.algorithm.actor_critic.max_iterations), 1)
        return float(p.chamfer_weight) * max(0.0, 1.0 - frac / float(p.chamfer_until))

    # ---- one iteration -------------------------------------------------------------------------------
    def ac_iteration_step(self, progress: RunProgress) -> bool:
        """One actor step through the writer (and D's steps on its writing); the run stops at max_iterations."""
        s = self.update(self.chamfer_weight(progress.ac_iteration + 1))
        if s.get("finite/states", 1.0) < 1:
            raise RuntimeError(
                f"a varied state's skeleton had not settled after the thinning's fixed iterations at "
                f"{progress.next_iteration()} (calligraphy/fit/skeleton.py thin_checked: raise its bound)"
            )
        record_steps(progress, s, {"actor": 1, "discriminator": self.update.d_steps})
        progress.note(reward=s["actor/reward"])
        return False


def record_steps(progress: RunProgress, s: dict[str, float], steps: dict[str, int]) -> None:
    """The NaN guard on a read-back update's flags, then each network's steps and metrics recorded."""
    for name, n in steps.items():
        if n and s[f"finite/{name}"] < 1:
            loss = sum(v for k, v in s.items() if k.startswith(f"{name}/loss_"))
            raise progress.nonfinite(f"the {name} loss became {loss}")
    for name, n in steps.items():
        if n:
            prefix = f"{name}/"
            progress.record(name, {k[len(prefix) :]: v for k, v in s.items() if k.startswith(prefix)}, n)


class SupervisedTrainer(PathwiseTrainer):
    """Behaviour cloning on the training split's fitted waypoints (privileged labels)."""

    needs_gan = False
    uses_discriminator = False
    paired = False

    def update_unsupported(self) -> str | None:
        return None if self.device.type == "cuda" else "CUDA graphs need a CUDA device"  # no writer in it

    def make_networks(self) -> tuple[dict, dict, dict, dict]:
        """The paper's networks but the critic, and the behaviour-cloning loss of the actor."""
        a = self.cfg.algorithm
        if a.actor_critic.state != "dataset":
            raise ValueError(
                "algorithm=supervised clones the fitted waypoints of data set strokes: algorithm.actor_critic.state must be 'dataset'"
            )
        nets = make_paper_networks(self.cfg, self.n_classes, self.action_dim, False, self.device, critic=False)
        if self.cfg.actor_init:
            warm_start_actor(nets["actor"], self.cfg.actor_init, self.device)
        modules = factory.as_modules(nets)
        opt = factory.make_optimizers(
            a, nets, capturable=self.ac_unsupported is None, gan_capturable=self.gan_unsupported is None
        )
        fitted = fitted_waypoints(
            self.train_ds, make_writer_config(self.cfg.robot), FitConfig(**plain(a.fit)), device=self.device
        )
        self.fitted = fitted.reshape(len(self.train_ds), -1).to(self.device)
        return nets, modules, {"actor": BehaviourCloningLoss(modules["actor"])}, opt

    def make_updates(self) -> tuple:
        return SupervisedUpdate(self, self.ac_unsupported), None

    def ac_iteration_step(self, progress: RunProgress) -> bool:
        s = self.update()
        record_steps(progress, s, {"actor": 1})
        progress.note(reward=-s["actor/loss_actor"])
        return False
