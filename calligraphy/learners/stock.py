"""TorchRL's DDPG, TD3, SAC and PPO on the sub-action env (``algorithm=ddpg|td3|sac|ppo``, ``env.sub_actions=K``).

A collector (``torchrl.collectors.Collector``) runs the algorithm's exploration policy in the batched
``CalligraphyEnv``; the off-policy algorithms keep its frames in a ``TensorDictReplayBuffer`` and take
``updates_per_step`` updates per env step of their ``torchrl.objectives`` loss, the targets following by
``SoftUpdate``; PPO takes its epochs over each collection with GAE advantages.  One collection is one
actor-critic iteration of the project's loop, so run folders, checkpoints, the status, the evaluation
(the policy written K steps at a time as the project's actor, ``StrokeActor``) and write.py are the
paper's.  With ``env.reward=discriminator`` the sub-action discriminator D(canvas | t, class) takes its
WGAN steps on each collection's canvases against the data's partial strokes (calligraphy/learn/).

The checkpoint holds the replay buffer's rows written and its ring's position (``replay_rows``: binary
images as bool, a quarter of their float size); not the collector's episode in progress: a resumed run's
collector starts a fresh episode, so a resumed run is close to, not equal to, the uninterrupted one.
"""

from __future__ import annotations

import torch
from tensordict import TensorDict
from tensordict.nn import TensorDictModule
from torchrl.collectors import Collector
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

from calligraphy.config.structure import structure_of
from calligraphy.config.values import make_device, make_writer_config, plain
from calligraphy.core.checkpoint import fingerprint
from calligraphy.data.from_config import make_dataset
from calligraphy.data.oracle import oracle_actions
from calligraphy.fit.cache import fitted_waypoints
from calligraphy.learn.factory import lipschitz_settings
from calligraphy.learn.partial_strokes import PartialStrokes
from calligraphy.learn.sampler import StateSampler
from calligraphy.learn.subaction_reward import SubActionDiscriminator, SubActionScore
from calligraphy.learners.paper import WritingLearner, data_fingerprint, guard
from calligraphy.learners.progress import RunProgress
from calligraphy.learners.stock_agents import CRITICS, make_agent
from calligraphy.nets import build
from calligraphy.nets.models import Discriminator
from envs import CalligraphyEnv, RobotWriter
from envs.rewards import iou
from losses import WGANDiscriminatorLoss

LEARNING_RATES = {"actor": "actor_lr", "qvalue": "critic_lr", "value": "critic_lr", "alpha": "lr"}


class StockTrainer(WritingLearner):
    """The learner of one run: the env, TorchRL's agent, its collector and replay buffer, D where it is the reward.
    Its actor (``nets["actor"]``, a ``StrokeActor``) writes the policy's K steps: the whole stroke's waypoints."""

    needs_gan, paired, noise, gan_update = False, False, None, None

    def __init__(self, cfg, device: torch.device | None = None):
        self.cfg, a = cfg, cfg.algorithm
        self.stock = plain(a.stock)
        self.device = device or make_device(cfg.device)
        torch.manual_seed(cfg.seed)
        self.fingerprint = fingerprint(structure_of(cfg))
        self.train_ds = make_dataset(cfg.data, "train")
        self.data_fingerprint = data_fingerprint(self.train_ds)
        self.n_classes, self.batch, self.k = len(self.train_ds.classes), int(a.batch_size), int(cfg.env.sub_actions)
        writer = RobotWriter(make_writer_config(cfg.robot), seed=cfg.seed)
        nets = build.make_stock_networks(cfg, self.n_classes, writer)
        self.nets = {k: v.to(self.device) for k, v in nets.items()}
        self.adversary = self.make_adversary(writer) if cfg.env.reward == "discriminator" else None
        reward = SubActionScore(self.nets["discriminator"], self.k) if self.adversary else cfg.env.reward
        self.env = CalligraphyEnv(
            batch_size=self.batch,
            device=self.device,
            writer=writer,
            source=self.train_ds.as_source(),
            reward=reward,
            seed=cfg.seed,
            sub_actions=self.k,
            reward_timing=cfg.env.timing,
        )
        self.action_dim = self.env.action_spec.shape[-1]
        self.agent = make_agent(a.name, self.nets, self.env.action_spec_unbatched, a.stock, self.device)
        self.opt = self.make_optimizers()
        self.sampler = StateSampler(
            self.train_ds.images,
            self.train_ds.labels,
            self.n_classes,
            None,
            state="dataset",
            paired=False,
            class_mismatch_fraction=0.0,
            mismatch_fraction=0.0,
            seed=cfg.seed,
            device=self.device,
        )
        self.frames = self.updates = 0
        self.replay, self.collector, self._batches = None, None, None
        self.restored_replay: dict | None = None  # a checkpoint's buffer rows, written into the buffer start() makes

    @property
    def uses_discriminator(self) -> bool:
        return self.adversary is not None

    # ---- the parts ---------------------------------------------------------------------------------
    def make_adversary(self, writer: RobotWriter) -> SubActionDiscriminator:
        """D(canvas | t, class) of the paper's discriminator, one embedding entry per (class, step); its real
        side the training strokes' first t/K (the medians' waypoints, or the fitter's)."""
        m, a = plain(self.cfg.model), self.cfg.algorithm
        d = Discriminator(
            tuple(m["discriminator_channels"]),
            m["discriminator_hidden"],
            n_classes=self.n_classes * self.k,
            embed_dim=m["embed_dim"],
            slope=m["leaky_slope"],
            resolution=self.cfg.robot.resolution,
        ).to(self.device)
        self.nets["discriminator"] = d
        if self.stock["partial_strokes"] == "fit":
            waypoints = fitted_waypoints(self.train_ds, writer.config, device=self.device)
        else:
            waypoints = oracle_actions(self.train_ds, writer.config).reshape(len(self.train_ds), -1, 3)
        partial = PartialStrokes(waypoints, self.train_ds.labels, self.k, writer, self.device)
        module = TensorDictModule(d, in_keys=["image", "label"], out_keys=["score"])
        loss = WGANDiscriminatorLoss(module, **lipschitz_settings(a))
        opt = torch.optim.Adam(d.parameters(), lr=a.discriminator_lr or a.lr, betas=tuple(a.adam_betas))
        return SubActionDiscriminator(partial, loss, opt, self.stock["discriminator_steps"], self.cfg.seed)

    def make_optimizers(self) -> dict[str, torch.optim.Optimizer]:
        a = plain(self.cfg.algorithm)
        return {
            name: torch.optim.Adam(params, lr=a[LEARNING_RATES[name]] or a["lr"], betas=tuple(a["adam_betas"]))
            for name, (params, _) in self.agent.groups.items()
        }

    def start(self) -> None:
        """The collector and the replay buffer, made on the first iteration (after a checkpoint, if any, is loaded,
        so the collector's first reset draws from the restored generators)."""
        s = self.stock
        random_frames = 0 if self.agent.on_policy else s["off_policy"]["init_random_frames"]
        self.collector = Collector(
            self.env,
            self.agent.explore,
            frames_per_batch=self.batch * self.k * s["episodes_per_batch"],
            total_frames=-1,
            init_random_frames=max(random_frames - self.frames, 0),
            device=self.device,
            auto_register_policy_transforms=False,  # no policy here needs an env transform (InitTracker: OU noise)
        )
        self._batches = iter(self.collector)
        if not self.agent.on_policy:
            storage = LazyTensorStorage(s["off_policy"]["buffer_size"], device=self.device)
            self.replay = TensorDictReplayBuffer(storage=storage, batch_size=s["sample_size"])
            if self.restored_replay is not None:
                restore_replay_rows(self.replay, self.restored_replay, self.device)
                self.restored_replay = None

    def graph_notes(self) -> dict[str, str | None]:
        return {"cuda_graph": "uncaptured: TorchRL's collector and loss modules", "gan_cuda_graph": None}

    # ---- one iteration: a collection and the updates on it ---------------------------------------------
    def gan_iteration_step(self, progress: RunProgress) -> None:
        raise RuntimeError("TorchRL's algorithms have no GAN pre-training phase")

    def ac_iteration_step(self, progress: RunProgress) -> bool:
        if self._batches is None:
            self.start()
        batch = next(self._batches)
        self.frames += batch.numel()
        if self.adversary is not None and self.adversary.steps > 0:
            self.train_discriminator(batch, progress)
        losses = self.ppo_update(batch, progress) if self.agent.on_policy else self.off_policy_update(batch, progress)
        if losses:
            critic = CRITICS[self.cfg.algorithm.name]
            progress.record("actor", {k: v for k, v in losses.items() if k not in self.agent.groups[critic][1]})
            critic_loss = sum(losses[k] for k in self.agent.groups[critic][1])
            progress.record("critic", {"loss_critic": critic_loss})
            progress.critic_stepped(critic_loss)
        progress.note(**episode_metrics(batch))
        return False  # the stop is algorithm.actor_critic.max_iterations

    def train_discriminator(self, batch, progress: RunProgress) -> None:
        nxt = batch["next"]
        canvas = nxt["written"].reshape(-1, *nxt["written"].shape[-3:])
        label, step = batch["label"].reshape(-1), nxt["step"].reshape(-1)
        values = self.adversary.train(canvas, label, step)
        guard(progress, "discriminator", values["loss_discriminator"] if values.pop("finite") else float("nan"))
        progress.record("discriminator", values, self.adversary.steps)

    def step_groups(self, out, groups: list[str], progress: RunProgress) -> None:
        """Backward of the named groups' loss terms and their optimisers' steps (every gradient zeroed first)."""
        for opt in self.opt.values():
            opt.zero_grad(set_to_none=True)
        total = sum(out[term] for g in groups for term in self.agent.groups[g][1])
        guard(progress, "+".join(groups), float(total.detach()))
        total.backward()
        for g in groups:
            self.opt[g].step()

    def off_policy_update(self, batch, progress: RunProgress) -> dict[str, float]:
        self.replay.extend(batch.reshape(-1))
        off = self.stock["off_policy"]
        if self.frames < off["init_random_frames"]:
            return {}
        totals: dict[str, list[float]] = {}
        for _ in range(self.k * self.stock["episodes_per_batch"] * off["updates_per_step"]):
            out = self.agent.loss(self.replay.sample().to(self.device))
            self.updates += 1
            groups = [g for g in self.agent.groups if self.updates % self.agent.delays.get(g, 1) == 0]
            self.step_groups(out, groups, progress)
            if "actor" in groups:  # TD3: the targets follow when the actor steps
                self.agent.updater.step()
            for g in groups:
                for term in self.agent.groups[g][1]:
                    totals.setdefault(term, []).append(float(out[term].detach()))
        return {term: sum(v) / len(v) for term, v in totals.items()}

    def ppo_update(self, batch, progress: RunProgress) -> dict[str, float]:
        with torch.no_grad():
            self.agent.advantage(batch)
        flat = batch.reshape(-1)
        size, totals, count = self.stock["sample_size"], {}, 0
        groups = list(self.agent.groups)
        for _ in range(int(self.stock["ppo"]["epochs"])):
            for idx in torch.randperm(len(flat), device=self.device).split(size):
                out = self.agent.loss(flat[idx])
                self.step_groups(out, groups, progress)
                self.updates, count = self.updates + 1, count + 1
                for g in groups:
                    for term in self.agent.groups[g][1]:
                        totals[term] = totals.get(term, 0.0) + float(out[term].detach())
        return {k: v / max(count, 1) for k, v in totals.items()}

    # ---- the checkpoint --------------------------------------------------------------------------------
    def state_dict(self) -> dict:
        """The networks (the policy inside the actor), the loss (its target networks, SAC's temperature),
        the optimisers, D's, the counters and the random generators."""
        rng = {"data": self.sampler.rng.get_state(), "torch": torch.get_rng_state(), "env": self.env.rng_state()}
        adversary = None
        if self.adversary is not None:
            adversary = {"optimizer": self.adversary.optimizer.state_dict(), "rng": self.adversary.rng.get_state()}
        return {
            "models": {k: v.state_dict() for k, v in self.nets.items() if k != "policy"},
            "loss": self.agent.loss.state_dict(),
            "optimizers": {k: v.state_dict() for k, v in self.opt.items()},
            "adversary": adversary,
            "counters": {"frames": self.frames, "updates": self.updates},
            "rng": rng,
            "replay": replay_rows(self.replay) if self.replay is not None else self.restored_replay,
        }

    def load_state_dict(self, state: dict) -> None:
        for k, net in self.nets.items():
            if k != "policy":
                net.load_state_dict(state["models"][k])
        self.agent.loss.load_state_dict(state["loss"])
        for k, opt in self.opt.items():
            opt.load_state_dict(state["optimizers"][k])
        if self.adversary is not None:
            self.adversary.optimizer.load_state_dict(state["adversary"]["optimizer"])
            self.adversary.rng.set_state(state["adversary"]["rng"])
        self.frames, self.updates = int(state["counters"]["frames"]), int(state["counters"]["updates"])
        self.restored_replay = state.get("replay")  # a checkpoint from before the buffer was saved has none
        self.sampler.rng.set_state(state["rng"]["data"])
        torch.set_rng_state(state["rng"]["torch"])
        self.env.set_rng_state(state["rng"]["env"])


def replay_rows(replay: TensorDictReplayBuffer) -> dict | None:
    """The buffer's rows written, in storage order (not its whole capacity), its writer's ring position, and
    which of its float entries are binary (images), kept as bool; None while it is empty."""
    n = len(replay)
    if n == 0:
        return None
    flat = replay.storage[torch.arange(n)].flatten_keys("/").to("cpu")
    # a float entry of only 0s and 1s goes back exactly from bool: its dtype's name kept beside it
    binary = {
        k: str(v.dtype).removeprefix("torch.")
        for k, v in flat.items()
        if v.is_floating_point() and bool(((v == 0) | (v == 1)).all())
    }
    rows = {k: (v.bool() if k in binary else v) for k, v in flat.items()}
    return {"rows": rows, "binary": binary, "writer": replay.writer.state_dict()}


def restore_replay_rows(replay: TensorDictReplayBuffer, state: dict, device) -> None:
    """``replay_rows``' rows written back into an empty buffer, in storage order, and its ring's position."""
    binary = state["binary"]
    rows = {k: (v.to(getattr(torch, binary[k])) if k in binary else v) for k, v in state["rows"].items()}
    n = len(next(iter(rows.values())))
    replay.extend(TensorDict(rows, batch_size=[n]).unflatten_keys("/").to(device))
    replay.writer.load_state_dict(state["writer"])


def episode_metrics(batch) -> dict[str, float]:
    """The collection's mean reward per step and, over the strokes it finished, the return and the IoU with the target."""
    nxt = batch["next"]
    done = nxt["done"].reshape(-1)
    out = {"reward": float(nxt["reward"].mean())}
    if bool(done.any()):
        out["return"] = float(nxt["reward"].sum()) / int(done.sum())
        target = batch["observation"].reshape(-1, *batch["observation"].shape[-3:])[done]
        written = nxt["written"].reshape(-1, *nxt["written"].shape[-3:])[done]
        out["iou"] = float(iou(target, written).mean())
    return out
