"""One actor-critic iteration of Algorithm 1 (lines 12-17), written once.

``ActorCriticUpdate`` takes a TensorDict of the iteration's random draws (the labels and G's noise
z, or data set rows; the exploration noise; the replay buffer's slots and samples) and does the rest
on the run's device: the states, the actor's actions, the robot's writing, the reward, the actor's
step (Eq. 6), the replay buffer's write and the critic's steps (Eq. 5, on the current batch or on
replayed ones, re-scored by the current discriminator where asked).  It returns one small vector of
losses and flags, the iteration's single host read-back.

On the CPU it runs as it is.  On a GPU the same function is captured as a CUDA graph by tensordict's
``CudaGraphModule`` (one graph for each combination of "actor steps" and "critic steps" that the
schedule uses), with capturable Adam, as TorchRL's sota scripts do; what a graph cannot hold (the
camera path's OpenCV, servo noise's random stream) runs the function uncaptured.  The host draws
every random number from the run's generators, in the same order on every device, so a CPU run and
a GPU run follow the same streams.

The NaN guard reads the vector after the steps: a non-finite loss or action raises before anything
is saved, so the checkpoint on disk stays the last good state (``RunProgress.nonfinite``).
"""

from __future__ import annotations

import torch
from tensordict import TensorDict

from calligraphy.learn.capture import CapturedUpdate, cuda_graph_mode
from calligraphy.nets.models import pair

# the read-back vector, in this order
STATS = (
    "loss_actor",
    "actor_pred_value",
    "loss_logits_penalty",
    "loss_critic",
    "critic_pred_value",
    "critic_target_value",
    "reward",
    "ou_norm",
    "action_ok",
    "unreachable",
)


class ActorCriticUpdate:
    """Lines 12-17 of Algorithm 1 for ``trainer``'s networks, losses, optimisers, writer and replay ring."""

    def __init__(self, trainer, unsupported: str | None):
        """``unsupported``: why the update runs uncaptured (None: it is a CUDA graph)."""
        t = self.t = trainer
        ac = t.cfg.algorithm.actor_critic
        self.from_dataset = ac.state == "dataset"
        self.critic_steps = int(ac.critic_steps) if t.replay is not None else 1
        self.rescore = t.replay is not None and t.uses_discriminator and bool(t.cfg.algorithm.replay_buffer.rescore)
        self.run = CapturedUpdate(self.body, unsupported, t.device, cuda_graph_mode(t.cfg) == "true")
        self.last_action: torch.Tensor | None = None  # the last iteration's actions, for the writer's error message

    # ---- the host's part: the random draws, in the eager order --------------------------------------
    def draws(self) -> TensorDict:
        t = self.t
        d = {}
        if self.from_dataset:
            idx = t.sampler.sample_index(t.batch)
            d["index"], d["label"] = idx, t.sampler.labels[idx]
        else:
            d["label"] = t.sampler.sample_labels(t.batch)
            d["z"] = t.sampler.noise_batch(t.batch)
        if t.noise is not None:
            d["noise"] = t.noise.draw((t.batch, t.action_dim), t.device).expand(t.batch, t.action_dim)
        if t.replay is not None:
            slots, index = t.replay.plan(t.batch, self.critic_steps, t.sampler.rng)
            d["replay_slots"], d["replay_index"] = slots.to(t.device), index.to(t.device)
        return TensorDict(d, batch_size=[], device=t.device)

    def __call__(self, actor: bool, critic: bool) -> dict[str, float]:
        """One iteration: draw, run (captured or not), read back."""
        out = self.run(self.draws(), actor=actor, critic=critic)
        self.last_action = out["action"]
        return dict(zip(STATS, out["stats"].tolist()))

    @property
    def capture(self) -> bool:
        return self.run.capture

    @capture.setter
    def capture(self, value: bool) -> None:
        self.run.capture = value

    @property
    def graph_note(self) -> str:
        """ "captured", or why the update runs uncaptured."""
        return self.run.graph_note

    # ---- the device's part ---------------------------------------------------------------------------
    def states(self, td: TensorDict) -> torch.Tensor:
        t = self.t
        if self.from_dataset:
            return t.sampler.images[td["index"]]
        return t.nets["generator"](td["z"], td["label"])

    def reward(self, state: torch.Tensor, written: torch.Tensor, labels: torch.Tensor) -> torch.Tensor:
        t = self.t
        if t.uses_discriminator:
            return t.nets["discriminator"](pair(state, written) if t.paired else written, labels)
        return t.env.final_score(state, written, labels)

    def step(self, name: str, out: TensorDict) -> None:
        """Backward and the optimiser step of ``name``; the gradients go back to None (TorchRL's pattern)."""
        sum(v for k, v in out.items() if k.startswith("loss_")).backward()
        self.t.opt[name].step()
        self.t.opt[name].zero_grad(set_to_none=True)

    def body(self, td: TensorDict, actor: bool, critic: bool) -> TensorDict:
        t = self.t
        for name in ("actor", "critic"):  # fresh gradients (allocated in the graph's pool when captured)
            t.opt[name].zero_grad(set_to_none=True)
        labels = td["label"]
        with torch.no_grad():
            state = self.states(td)
            batch = t.modules["actor"](
                TensorDict({"observation": state, "label": labels}, batch_size=[t.batch], device=t.device)
            )
            action = batch["action"]
            if t.noise is not None:
                action = (action + td["noise"]).clamp(0.0, 1.0)
            batch["action"] = action
            written = t.env.writer.write(action, check=False)
            reward = self.reward(state, written.image, labels)
            batch["next"] = TensorDict(
                {"reward": reward, "written": written.image}, batch_size=[t.batch], device=t.device
            )
        zero = torch.zeros((), device=t.device)
        values = dict.fromkeys(STATS, zero)
        if actor:
            out = t.losses["actor"](batch)
            values.update(
                loss_actor=out["loss_actor"].detach(),
                actor_pred_value=out["pred_value"],
                loss_logits_penalty=out.get("loss_logits_penalty", zero).detach(),
            )
            self.step("actor", out)
        if t.replay is not None:
            t.replay.write(td["replay_slots"], batch)
        if critic:
            for s in range(self.critic_steps):
                rows = batch if t.replay is None else t.replay.read(td["replay_index"][s])
                if self.rescore:  # the discriminator of now scores the replayed writing (it changes at each refresh)
                    with torch.no_grad():
                        rows["next", "reward"] = self.reward(
                            rows["observation"], rows["next", "written"], rows["label"]
                        )
                out = t.losses["critic"](rows)
                self.step("critic", out)
            values.update(
                loss_critic=out["loss_critic"].detach(),
                critic_pred_value=out["pred_value"],
                critic_target_value=out["target_value"],
            )
        finite = torch.isfinite(action).all()
        values.update(
            reward=reward.mean(),
            ou_norm=t.noise.state.norm() if t.noise is not None else zero,
            action_ok=(finite & (action >= 0).all() & (action <= 1).all()).float(),
            unreachable=written.flagged.any().float(),
        )
        return TensorDict(
            {"stats": torch.stack([values[k].float().reshape(()) for k in STATS]), "action": action.detach()},
            batch_size=[],
        )
