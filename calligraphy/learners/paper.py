"""Algorithm 1 of the paper: GAN pre-training, then the single-step actor-critic with the robot.

A ``Trainer`` is the learner: it builds its parts once (data, env, networks, losses, optimisers,
noise, stop rule, replay, sampler and its updates, calligraphy/learn/), and makes one iteration of each
phase (``gan_iteration_step``: calligraphy/learn/gan_update.py; ``ac_iteration_step``:
calligraphy/learn/ac_update.py), recording its steps and metrics into the run's progress
(calligraphy/learners/progress.py).  The loop that schedules the iterations, logs and checkpoints is
calligraphy/run/loop.py; the checkpoint holds the learner's ``state_dict`` beside the progress's.
Another learner (calligraphy/learners/pathwise.py, chao.py) is a subclass that builds other parts
(``make_networks``, ``make_updates``) and makes another iteration.
"""

from __future__ import annotations

import hashlib
import math
from pathlib import Path

import torch
from tensordict import TensorDict

from calligraphy.config.structure import structure_of
from calligraphy.config.values import make_device, plain
from calligraphy.core.checkpoint import CHECKPOINT, CheckpointError, fingerprint, load_checkpoint
from calligraphy.data.from_config import make_dataset
from calligraphy.learn import factory, gan_update
from calligraphy.learn.ac_update import ActorCriticUpdate
from calligraphy.learn.capture import cuda_graph_mode, graph_unsupported, writer_unsupported
from calligraphy.learn.exploration import GaussianNoise, SharedOUNoise
from calligraphy.learn.gan_update import GANUpdate
from calligraphy.learn.sampler import StateSampler
from calligraphy.learn.stopping import TerminalThreshold
from calligraphy.learners.progress import RunProgress
from calligraphy.nets import build
from calligraphy.nets.models import pair


def data_fingerprint(dataset) -> str:
    """Hash of the training data a run learns from (images, labels, classes): a resume or an
    evaluation on other data than the checkpoint's is refused."""
    h = hashlib.sha256(",".join(map(str, dataset.classes)).encode())
    h.update(dataset.images.detach().cpu().contiguous().numpy().tobytes())
    h.update(dataset.labels.detach().cpu().contiguous().numpy().tobytes())
    return h.hexdigest()[:16]


def make_noise(ex, action_dim: int, batch: int, seed: int, device: torch.device):
    """The exploration noise of ``algorithm.exploration`` (None: none)."""
    if ex.type == "ou":
        return SharedOUNoise(
            action_dim,
            ex.theta,
            ex.sigma,
            dt=ex.dt,
            reset_every=ex.reset_every,
            seed=seed,
            batch_size=None if ex.shared else batch,
        ).to(device)
    if ex.type == "gaussian":  # not in the paper: per-stroke noise (conf/algorithm/paper.yaml)
        return GaussianNoise(action_dim, ex.sigma, seed=seed).to(device)
    if ex.type == "none":
        return None
    raise ValueError(f"unknown exploration {ex.type!r}; expected 'ou', 'gaussian' or 'none'")


def make_paper_networks(cfg, n_classes: int, action_dim: int, paired: bool, device, critic: bool = True) -> dict:
    """The paper's four networks on ``device``; ``critic=False``: without the critic, which is built all
    the same and left out, so torch's generator has drawn what it draws for the paper's run."""
    nets = build.make_networks(cfg.model, n_classes, action_dim, cfg.robot.resolution, paired=paired)
    return {k: v.to(device) for k, v in nets.items() if critic or k != "critic"}


def warm_start_actor(actor: torch.nn.Module, run_dir, device) -> None:
    """``actor_init=<run>``: the actor starts as that run's trained actor (e.g. a pathwise or
    supervised run), with its own copy of the convolutions it was trained with, so that the GAN
    pre-training of this run (which trains the discriminator's trunk) leaves it as it was."""
    path = Path(run_dir) / CHECKPOINT if Path(run_dir).is_dir() else Path(run_dir)
    try:
        models = load_checkpoint(path)["models"]
    except CheckpointError as e:
        raise ValueError(f"actor_init: {e}") from None
    theirs = models.get("actor", {})
    shapes = {k: tuple(v.shape) for k, v in theirs.items()}
    if shapes != {k: tuple(v.shape) for k, v in actor.state_dict().items()}:
        raise ValueError(
            f"actor_init: the actor of {path} has another architecture than this run's (model settings, classes or action size differ)"
        )
    actor.own_trunk()  # no longer the discriminator's: D's training cannot move it
    actor.load_state_dict({k: v.to(device) for k, v in theirs.items()})


class WritingLearner:
    """What every learner's trained actor does: ``nets["actor"]`` (images, labels) -> the whole stroke's
    actions, and its env's robot writing them (the evaluation, the image grids and policy.pt use these)."""

    @torch.no_grad()
    def policy(self, images: torch.Tensor, labels: torch.Tensor) -> torch.Tensor:
        """The trained actor, without exploration: images (N, 1, H, W) -> actions (N, 3i)."""
        return self.nets["actor"](images.to(self.device), labels.to(self.device))

    @torch.no_grad()
    def write(self, actions: torch.Tensor) -> torch.Tensor:
        return self.env.writer.write(actions).image

    def rewind_draws(self) -> None:
        """Before anything but the next iteration draws from the run's generators or saves them (the loop
        calls it): a learner that draws an iteration ahead puts them back (``PathwiseUpdate.rewind_draws``)."""


class Trainer(WritingLearner):
    def __init__(self, cfg, device: torch.device | None = None):
        self.cfg = cfg
        a = cfg.algorithm
        self.device = device or make_device(cfg.device)
        torch.manual_seed(cfg.seed)
        self.fingerprint = fingerprint(structure_of(cfg))
        self.train_ds = make_dataset(cfg.data, "train")
        self.data_fingerprint = data_fingerprint(self.train_ds)
        self.n_classes = len(self.train_ds.classes)
        self.batch = int(a.batch_size)
        self.env = factory.make_env(cfg, self.train_ds, self.device, self.batch, cfg.seed)
        self.action_dim = self.env.writer.config.action_size
        # why each phase's update runs uncaptured (None: a CUDA graph), known before its optimisers are made;
        # algorithm.cuda_graph=true holds the actor-critic phase to it (a GPU's GAN phase can always be one)
        self.ac_unsupported = graph_unsupported(cfg, self.update_unsupported())
        gan_off = cuda_graph_mode(cfg) == "false"
        self.gan_unsupported = "algorithm.cuda_graph=false" if gan_off else gan_update.unsupported(self.device)
        self.nets, self.modules, self.losses, self.opt = self.make_networks()
        self.noise = make_noise(a.exploration, self.action_dim, self.batch, cfg.seed, self.device)
        self.stop_rule = TerminalThreshold(**plain(a.stop))
        self.replay = factory.make_replay_buffer(a, self.device)
        self.sampler = self.make_sampler()
        self.update, self.gan_update = self.make_updates()

    # ---- the parts ---------------------------------------------------------------------------------
    def update_unsupported(self) -> str | None:
        """Why this learner's iteration cannot be a CUDA graph on this run (None: it can)."""
        return writer_unsupported(self.device, self.env.writer)

    def make_networks(self) -> tuple[dict, dict, dict, dict]:
        """(networks, their TensorDict modules, losses, optimisers)."""
        a = self.cfg.algorithm
        nets = make_paper_networks(self.cfg, self.n_classes, self.action_dim, self.paired, self.device)
        if self.cfg.actor_init:  # before the losses take the actor's parameters
            warm_start_actor(nets["actor"], self.cfg.actor_init, self.device)
        modules = factory.as_modules(nets, paired=self.paired)
        # capturable Adam where an update will be a CUDA graph (its steps run inside it)
        opt = factory.make_optimizers(
            a, nets, capturable=self.ac_unsupported is None, gan_capturable=self.gan_unsupported is None
        )
        return nets, modules, factory.make_losses(a, modules), opt

    def make_sampler(self) -> StateSampler:
        g = self.cfg.algorithm.gan
        return StateSampler(
            self.train_ds.images,
            self.train_ds.labels,
            self.n_classes,
            self.nets.get("generator"),
            state=self.cfg.algorithm.actor_critic.state,
            paired=self.paired,
            class_mismatch_fraction=g.class_mismatch_fraction,
            mismatch_fraction=g.mismatch_fraction,
            seed=self.cfg.seed,
            device=self.device,
        )

    def make_updates(self) -> tuple:
        """(the actor-critic update, the GAN pre-training update): captured where the run allows."""
        return ActorCriticUpdate(self, self.ac_unsupported), GANUpdate(self, self.gan_unsupported)

    @property
    def paired(self) -> bool:
        """The conditional reward: D judges the pair (state, written), real pairs being (x, x)."""
        return self.cfg.algorithm.actor_critic.reward == "paired_discriminator"

    @property
    def uses_discriminator(self) -> bool:
        return self.cfg.algorithm.actor_critic.reward in ("discriminator", "paired_discriminator")

    @property
    def needs_gan(self) -> bool:
        """GAN pre-training only where its parts are used: G for the states, D for the reward."""
        return self.cfg.algorithm.actor_critic.state == "generator" or self.uses_discriminator

    def graph_notes(self) -> dict[str, str | None]:
        """ "captured", or why each phase's update runs uncaptured (None: the learner has no such phase)."""
        return {
            "cuda_graph": self.update.graph_note,
            "gan_cuda_graph": None if self.gan_update is None else self.gan_update.graph_note,
        }

    # ---- what the trained actor does --------------------------------------------------------------
    @torch.no_grad()
    def score(self, images: torch.Tensor, labels: torch.Tensor) -> torch.Tensor:
        return self.nets["discriminator"](images, labels)

    # ---- Algorithm 1, lines 2-10 ---------------------------------------------------------------------
    def gan_iteration_step(self, progress: RunProgress) -> None:
        """One GAN pre-training iteration (calligraphy/learn/gan_update.py: a CUDA graph on a GPU)."""
        u = self.gan_update
        s = u()
        for name, steps, flag, keys in (
            ("discriminator", u.d_steps, "d_finite", u.d_keys),
            ("generator", u.g_steps, "g_finite", u.g_keys),
        ):
            if s[flag] < 1:
                raise progress.nonfinite(f"the {name} loss became {sum(s[k] for k in keys if k.startswith('loss_'))}")
            progress.record(name, {k: s[k] for k in keys}, steps)

    # ---- Algorithm 1, lines 11-28 --------------------------------------------------------------------
    def ac_iteration_step(self, progress: RunProgress) -> bool:
        """One actor-critic iteration; True when the terminal threshold says stop."""
        ac = self.cfg.algorithm.actor_critic
        t = progress.ac_iteration + 1
        actor, critic = t % ac.actor_every == 0, t % ac.critic_every == 0
        s = self.update(actor, critic)
        self._check_written(s, progress)
        if actor:
            values = {"loss_actor": s["loss_actor"], "pred_value": s["actor_pred_value"]}
            if self.losses["actor"].logits_penalty > 0:
                values["loss_logits_penalty"] = s["loss_logits_penalty"]
            guard(progress, "actor", sum(v for k, v in values.items() if k.startswith("loss_")))
            progress.record("actor", values)
        if critic:
            guard(progress, "critic", s["loss_critic"])
            values = {
                "loss_critic": s["loss_critic"],
                "pred_value": s["critic_pred_value"],
                "target_value": s["critic_target_value"],
            }
            progress.record("critic", values, self.update.critic_steps)
            progress.critic_stepped(s["loss_critic"])
        if self.noise is not None:
            progress.note(ou_norm=s["ou_norm"])
        if ac.discriminator_every and t % ac.discriminator_every == 0 and self.uses_discriminator:
            self.refresh_discriminator(progress)
        progress.note(reward=s["reward"])
        if math.isnan(progress.last_critic_loss):  # no critic step yet: nothing for the stop rule to judge
            return False
        stop = self.stop_rule.update(progress.last_critic_loss, s["reward"])
        progress.note(R_d=self.stop_rule.r_d, R_s=self.stop_rule.r_s)
        return stop

    def refresh_discriminator(self, progress: RunProgress) -> None:
        """Every 1,000 iterations: the discriminator trains 5 iterations of Eq. 7 on the robot's writing
        (uncaptured: it runs once in a thousand iterations)."""
        for _ in range(self.cfg.algorithm.actor_critic.discriminator_steps):
            real, labels = self.sampler.sample_real(self.batch)
            state = self.sampler.generate(labels)
            written = self.write(self.policy(state, labels))
            if self.paired:
                written = pair(state, written)
            td = TensorDict(
                {
                    "real": self.sampler.real_pairs(real),
                    "generated": self.sampler.fakes(labels),
                    "written": written,
                    "label": labels,
                },
                batch_size=[self.batch],
            )
            self.eager_step("discriminator", self.losses["discriminator_mixed"](td), progress)
        progress.count("discriminator_refreshes")

    def eager_step(self, name: str, out: TensorDict, progress: RunProgress) -> None:
        """One optimiser step of ``name`` on ``out``'s losses, its loss checked first (the NaN guard)."""
        loss = sum(v for k, v in out.items() if k.startswith("loss_"))
        guard(progress, name, float(loss.detach()))
        opt = self.opt[name]
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        if name == "discriminator":
            self.losses["discriminator"].clip_weights()
        progress.record(name, {k: float(v.detach()) for k, v in out.items()})

    def _check_written(self, s: dict, progress: RunProgress) -> None:
        """What the checked writer would have refused: non-finite actions, or (``on_unreachable=error``)
        a waypoint out of the arm's reach, reported with the writer's own message."""
        flagged = s["unreachable"] > 0 and self.env.writer.config.on_unreachable == "error"
        if s["action_ok"] < 1 or flagged:
            if not bool(torch.isfinite(self.update.last_action).all()):
                raise progress.nonfinite("the actor's actions became non-finite (NaN or inf)")
            self.env.writer.write(self.update.last_action)  # raises the error that names the problem

    # ---- the checkpoint --------------------------------------------------------------------------------
    def state_dict(self) -> dict:
        """Every network and optimiser, the noise, the stop rule, the replay buffer and every random generator."""
        rng = {"data": self.sampler.rng.get_state(), "torch": torch.get_rng_state(), "env": self.env.rng_state()}
        if self.device.type == "cuda":
            rng["cuda"] = torch.cuda.get_rng_state(self.device)
        noise = self.noise
        return {
            "models": {k: v.state_dict() for k, v in self.nets.items()},
            "optimizers": {k: v.state_dict() for k, v in self.opt.items()},
            "noise": None if noise is None else {"buffers": noise.state_dict(), **noise.state_dict_extra()},
            "stop_rule": self.stop_rule.state_dict(),
            "rng": rng,
            "replay": None if self.replay is None else self.replay.state_dict(),
        }

    def load_state_dict(self, state: dict) -> None:
        """The learner as ``state_dict`` saw it; the optimisers take the config's rates, not the
        checkpoint's, so ``resume=RUN algorithm.lr=...`` applies."""
        for k, net in self.nets.items():
            net.load_state_dict(state["models"][k])
        a = plain(self.cfg.algorithm)
        for k, opt in self.opt.items():
            factory.load_optimizer(opt, state["optimizers"][k])
            for group in opt.param_groups:
                group["lr"], group["betas"] = a[f"{k}_lr"] or a["lr"], tuple(a["adam_betas"])
        if self.noise is not None and state["noise"] is not None:
            self.noise.load_state_dict(state["noise"]["buffers"])
            self.noise.load_state_dict_extra(state["noise"])
        self.stop_rule.load_state_dict(state["stop_rule"])
        if self.replay is not None and state.get("replay") is not None:
            self.replay.load_state_dict(state["replay"])
        self.sampler.rng.set_state(state["rng"]["data"])
        torch.set_rng_state(state["rng"]["torch"])
        self.env.set_rng_state(state["rng"]["env"])
        if "cuda" in state["rng"] and self.device.type == "cuda":
            torch.cuda.set_rng_state(state["rng"]["cuda"], self.device)


def guard(progress: RunProgress, name: str, loss: float) -> None:
    """The NaN guard: a non-finite loss stops the run, and nothing is saved after it: the checkpoint on
    disk, written before this iteration began, is the last good state."""
    if not math.isfinite(loss):
        raise progress.nonfinite(f"the {name} loss became {loss}")
