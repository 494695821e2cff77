"""Algorithm 1 of the paper: GAN pre-training, then the single-step actor-critic with the robot.

A ``Trainer`` is the learner: it builds the networks, losses and optimisers, and makes one iteration
of each phase (``gan_iteration_step``: calligraphy/learn/gan_update.py; ``ac_iteration_step``:
calligraphy/learn/ac_update.py) from the states its sampler draws (calligraphy/learn/sampler.py).  The loop that
schedules the iterations, logs and checkpoints is calligraphy/run/loop.py; the run's state, all in one
checkpoint so that a killed run resumes exactly, is calligraphy/run/state.py.  A new learner is a
subclass that overrides ``build_networks`` and ``ac_iteration_step`` (calligraphy/learners/pathwise.py).
"""

from __future__ import annotations

import math
from collections import Counter
from pathlib import Path

import torch
from tensordict import TensorDict

from calligraphy.config.structure import structure_of
from calligraphy.config.values import make_device, plain
from calligraphy.core.checkpoint import CHECKPOINT, fingerprint
from calligraphy.data.from_config import make_dataset
from calligraphy.learn import factory
from calligraphy.learn.exploration import GaussianNoise, SharedOUNoise
from calligraphy.learn.sampler import StateSampler
from calligraphy.learn.stopping import TerminalThreshold
from calligraphy.nets.build import make_networks
from calligraphy.nets.models import pair


class NonFiniteLossError(RuntimeError):
    """A loss or the actions became NaN or infinite; the run stopped before any parameter moved on them,
    and its checkpoint (written before the bad step) is its last good state."""


# the settings a NaN is usually cured by: every one a key of conf/algorithm/*.yaml
NAN_HINT = (
    "resume with a lower learning rate, e.g. resume=RUN algorithm.lr=0.0001 (or the network's own: "
    "algorithm.actor_lr, algorithm.critic_lr, algorithm.generator_lr, algorithm.discriminator_lr)"
)


def data_fingerprint(dataset) -> str:
    """Hash of the training data a run learns from (images, labels, classes): a resume or an
    evaluation on other data than the checkpoint's is refused."""
    import hashlib

    h = hashlib.sha256(",".join(map(str, dataset.classes)).encode())
    h.update(dataset.images.detach().cpu().contiguous().numpy().tobytes())
    h.update(dataset.labels.detach().cpu().contiguous().numpy().tobytes())
    return h.hexdigest()[:16]


class Trainer:
    graphed_update = True  # the actor-critic update may be a CUDA graph (calligraphy/learn/ac_update.py)

    def __init__(self, cfg, run_dir: str | Path, logger=None, device: torch.device | None = None):
        self.cfg, self.run_dir, self.logger = cfg, Path(run_dir), logger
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
        self.build_networks()
        ex = a.exploration
        if ex.type == "ou":
            self.noise = SharedOUNoise(
                self.action_dim,
                ex.theta,
                ex.sigma,
                dt=ex.dt,
                reset_every=ex.reset_every,
                seed=cfg.seed,
                batch_size=None if ex.shared else self.batch,
            ).to(self.device)
        elif ex.type == "gaussian":  # not in the paper: per-stroke noise (conf/algorithm/paper.yaml)
            self.noise = GaussianNoise(self.action_dim, ex.sigma, seed=cfg.seed).to(self.device)
        elif ex.type == "none":
            self.noise = None
        else:
            raise ValueError(f"unknown exploration {ex.type!r}; expected 'ou', 'gaussian' or 'none'")
        self.stop_rule = TerminalThreshold(**plain(a.stop))
        self.replay = factory.make_replay_buffer(a, self.device)
        g = a.gan
        self.sampler = StateSampler(
            self.train_ds.images,
            self.train_ds.labels,
            self.n_classes,
            self.nets.get("generator"),
            state=a.actor_critic.state,
            paired=self.paired,
            class_mismatch_fraction=g.class_mismatch_fraction,
            mismatch_fraction=g.mismatch_fraction,
            seed=cfg.seed,
            device=self.device,
        )
        self.counts: Counter = Counter()
        self.phase, self.gan_iteration, self.ac_iteration = "gan", 0, 0
        self.stopped_by: str | None = None
        self.last_critic_loss = math.nan
        self.metrics: dict[str, float] = {}
        self.history: list[dict] = []  # (phase, iteration, metrics) at every log point
        self.actor_at_start: dict | None = None  # the untrained actor, kept for the evaluation's "start"
        self.update = None  # the actor-critic update (calligraphy/learn/ac_update.py), built on first use
        self.gan_update = None  # the GAN pre-training update (calligraphy/learn/gan_update.py), built on first use
        self.gan_graph_note: str | None = None  # "captured", or why the GAN iterations run uncaptured
        self.graph_note: str | None = None  # "captured", or why the actor-critic update runs uncaptured
        self.saved_at: str | None = None  # where the last checkpoint was written
        self.stop_requested = lambda: False  # set by the run: SIGINT/SIGTERM stop at the next iteration boundary

    def build_networks(self) -> None:
        a = self.cfg.algorithm
        nets = make_networks(
            self.cfg.model, self.n_classes, self.action_dim, self.cfg.robot.resolution, paired=self.paired
        )
        self.nets = {k: v.to(self.device) for k, v in nets.items()}
        if self.cfg.actor_init:  # before the losses take the actor's parameters
            self.warm_start_actor(self.cfg.actor_init)
        self.modules = factory.as_modules(self.nets, paired=self.paired)
        self.losses = factory.make_losses(a, self.modules)
        # capturable Adam where the actor-critic update will be a CUDA graph (its steps run inside it)
        self.opt = factory.make_optimizers(
            a,
            self.nets,
            capturable=self.graphed_update and self.graph_unsupported() is None,
            gan_capturable=self.gan_graph_unsupported() is None,
        )

    def warm_start_actor(self, run_dir) -> None:
        """``actor_init=<run>``: the actor starts as that run's trained actor (e.g. a pathwise or
        supervised run), with its own copy of the convolutions it was trained with, so that the GAN
        pre-training of this run (which trains the discriminator's trunk) leaves it as it was."""
        import copy

        from calligraphy.core.checkpoint import CheckpointError, load_checkpoint

        path = Path(run_dir) / CHECKPOINT if Path(run_dir).is_dir() else Path(run_dir)
        try:
            models = load_checkpoint(path)["models"]
        except CheckpointError as e:
            raise ValueError(f"actor_init: {e}") from None
        actor = self.nets["actor"]
        mine = actor.state_dict()
        theirs = models.get("actor", {})
        shapes = {k: tuple(v.shape) for k, v in theirs.items()}
        if shapes != {k: tuple(v.shape) for k, v in mine.items()}:
            raise ValueError(
                f"actor_init: the actor of {path} has another architecture than this run's (model settings, classes or action size differ)"
            )
        actor.trunk = copy.deepcopy(actor.trunk)  # no longer the discriminator's: D's training cannot move it
        actor.load_state_dict({k: v.to(self.device) for k, v in theirs.items()})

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

    @torch.no_grad()
    def policy(self, images: torch.Tensor, labels: torch.Tensor) -> torch.Tensor:
        """The trained actor, without exploration: images (N, 1, H, W) -> actions (N, 3i)."""
        return self.nets["actor"](images.to(self.device), labels.to(self.device))

    @torch.no_grad()
    def write(self, actions: torch.Tensor) -> torch.Tensor:
        return self.env.writer.write(actions).image

    # ---- one optimiser step -----------------------------------------------------------------
    def step(self, name: str, out: TensorDict) -> None:
        loss = sum(v for k, v in out.items() if k.startswith("loss_"))
        self._guard(name, float(loss.detach()))
        opt = self.opt[name]
        opt.zero_grad(set_to_none=True)
        loss.backward()
        self._apply(name, {k: float(v.detach()) for k, v in out.items()})

    def _guard(self, name: str, loss: float) -> None:
        """The NaN guard: a non-finite loss stops the run, and nothing is saved after it: the checkpoint on
        disk, written before this iteration began, is the last good state."""
        if not math.isfinite(loss):
            self._nonfinite(f"the {name} loss became {loss}")

    def _check_actions(self, actions: torch.Tensor) -> None:
        if not bool(torch.isfinite(actions).all()):
            self._nonfinite("the actor's actions became non-finite (NaN or inf)")

    def _nonfinite(self, what: str) -> None:
        where = f"{self.phase} iteration {self.gan_iteration + 1 if self.phase == 'gan' else self.ac_iteration + 1}"
        raise NonFiniteLossError(
            f"{what} at {where}; the run stopped there and saved nothing after it: its last good state is the checkpoint "
            f"{self.run_dir / CHECKPOINT} ({self.saved_at or 'not saved yet'}): {NAN_HINT}"
        )

    def _apply(self, name: str, values: dict[str, float]) -> None:
        """The optimiser step of ``name`` on the gradients in place, and its metrics."""
        self.opt[name].step()
        if name == "discriminator":
            self.losses["discriminator"].clip_weights()
        self._record(name, values)

    def _record(self, name: str, values: dict[str, float]) -> None:
        """One step of ``name`` counted, and its metrics."""
        self.counts[name] += 1
        for k, v in values.items():
            self.metrics[f"train/{name}_{k}" if not k.startswith("loss_") else f"train/{k}"] = v

    # ---- Algorithm 1, lines 2-10 ---------------------------------------------------------------
    def gan_iteration_step(self) -> None:
        """One GAN pre-training iteration (calligraphy/learn/gan_update.py: a CUDA graph on a GPU)."""
        s = self.gan_updater()()
        for name, steps, flag, keys in (
            ("discriminator", self.gan_update.d_steps, "d_finite", self.gan_update.d_keys),
            ("generator", self.gan_update.g_steps, "g_finite", self.gan_update.g_keys),
        ):
            if s[flag] < 1:
                self._nonfinite(f"the {name} loss became {sum(s[k] for k in keys if k.startswith('loss_'))}")
            for _ in range(steps):
                self._record(name, {k: s[k] for k in keys})
        self.gan_iteration += 1

    # ---- Algorithm 1, lines 11-28 --------------------------------------------------------------
    @torch.no_grad()
    def score(self, images: torch.Tensor, labels: torch.Tensor) -> torch.Tensor:
        return self.nets["discriminator"](images, labels)

    def refresh_discriminator(self) -> None:
        """Every 1,000 iterations: the discriminator trains 5 iterations of Eq. 7 on the robot's writing."""
        ac = self.cfg.algorithm.actor_critic
        for _ in range(ac.discriminator_steps):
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
            self.step("discriminator", self.losses["discriminator_mixed"](td))
        self.counts["discriminator_refreshes"] += 1

    def ac_iteration_step(self) -> bool:
        """One actor-critic iteration; True when the terminal threshold says stop."""
        ac = self.cfg.algorithm.actor_critic
        t = self.ac_iteration + 1
        actor, critic = t % ac.actor_every == 0, t % ac.critic_every == 0
        s = self.updater()(actor, critic)
        self._check_written(s)
        if actor:
            values = {"loss_actor": s["loss_actor"], "pred_value": s["actor_pred_value"]}
            if self.losses["actor"].logits_penalty > 0:
                values["loss_logits_penalty"] = s["loss_logits_penalty"]
            self._guard("actor", sum(v for k, v in values.items() if k.startswith("loss_")))
            self._record("actor", values)
        if critic:
            self._guard("critic", s["loss_critic"])
            values = {
                "loss_critic": s["loss_critic"],
                "pred_value": s["critic_pred_value"],
                "target_value": s["critic_target_value"],
            }
            for _ in range(self.update.critic_steps):
                self._record("critic", values)
            self.last_critic_loss = s["loss_critic"]
        if self.noise is not None:
            self.metrics["train/ou_norm"] = s["ou_norm"]
        if ac.discriminator_every and t % ac.discriminator_every == 0 and self.uses_discriminator:
            self.refresh_discriminator()
        self.ac_iteration = t
        self.metrics["train/reward"] = s["reward"]
        if math.isnan(self.last_critic_loss):  # no critic step yet: nothing for the stop rule to judge
            return False
        stop = self.stop_rule.update(self.last_critic_loss, s["reward"])
        self.metrics["train/R_d"], self.metrics["train/R_s"] = self.stop_rule.r_d, self.stop_rule.r_s
        return stop

    def _check_written(self, s: dict) -> None:
        """What the checked writer would have refused: non-finite actions, or (``on_unreachable=error``)
        a waypoint out of the arm's reach, reported with the writer's own message."""
        flagged = s["unreachable"] > 0 and self.env.writer.config.on_unreachable == "error"
        if s["action_ok"] < 1 or flagged:
            self._check_actions(self.update.last_action)
            self.env.writer.write(self.update.last_action)  # raises the error that names the problem

    def updater(self):
        """The actor-critic update (calligraphy/learn/ac_update.py): a CUDA graph where ``algorithm.cuda_graph``
        and the run allow it, else the same function run as it is."""
        if self.update is None:
            from calligraphy.learn.ac_update import ActorCriticUpdate

            why = self.graph_unsupported()
            self.update = ActorCriticUpdate(self, capture=why is None)
            self.graph_note = why or "captured"
        return self.update

    @property
    def cuda_graph_mode(self) -> str:
        """``algorithm.cuda_graph`` as "auto", "true" or "false" (anything else is refused)."""
        mode = str(self.cfg.algorithm.cuda_graph).lower()
        if mode not in ("auto", "true", "false"):
            raise ValueError(f"algorithm.cuda_graph must be auto, true or false, got {mode!r}")
        return mode

    def graph_unsupported(self) -> str | None:
        """Why the actor-critic iteration runs uncaptured (None: it is a CUDA graph)."""
        from calligraphy.learn.ac_update import unsupported

        mode = self.cuda_graph_mode
        why = unsupported(self) if mode != "false" else "algorithm.cuda_graph=false"
        if why is not None and mode == "true":
            raise ValueError(f"algorithm.cuda_graph=true, but this run cannot use a CUDA graph: {why}")
        return why

    def gan_updater(self):
        """The GAN pre-training update: a CUDA graph where ``algorithm.cuda_graph`` and the device allow it."""
        if self.gan_update is None:
            from calligraphy.learn.gan_update import GANUpdate

            why = self.gan_graph_unsupported()
            self.gan_update = GANUpdate(self, capture=why is None)
            self.gan_graph_note = why or "captured"
        return self.gan_update

    def gan_graph_unsupported(self) -> str | None:
        """Why the GAN iteration runs uncaptured (None: it is a CUDA graph)."""
        from calligraphy.learn.gan_update import unsupported

        return unsupported(self) if self.cuda_graph_mode != "false" else "algorithm.cuda_graph=false"

    def where(self) -> str:
        """Where the run is: ``gan iteration 12`` or ``actor-critic iteration 3000 (done)``."""
        if self.phase == "gan":
            return f"gan iteration {self.gan_iteration}"
        return f"actor-critic iteration {self.ac_iteration}" + (" (done)" if self.phase == "done" else "")
