"""One actor-critic iteration of Algorithm 1 as a CUDA graph.

At batch 64 the iteration is a few hundred small kernels (G, the actor, the spline, IK, the two Warp
brush kernels, D, the critic, two backward passes); launched one by one from Python, through the
TorchRL env's and the losses' TensorDict plumbing, with a host read-back after each loss, the GPU
idles between them.  Here the device work of one iteration (Algorithm 1, lines 12-17: state, action
+ noise, the robot writes, the reward, the actor's and the critic's losses and gradients) is
captured once and replayed; the host copies in the iteration's random draws (z, OU noise, data set
indices, drawn from the same generators in the same order as the eager path), reads back one small
vector (losses, reward, validity flags) and applies the optimiser steps.

The eager path (``Trainer.ac_iteration_step`` through ``CalligraphyEnv.step``) stays the reference:
``tests/test_graphed.py`` checks that both give the same parameters, on CPU (the body run without
capture) and on CUDA (captured).  What a graph cannot hold falls back to the eager path, named by
``unsupported``: the camera path and servo noise (host-side OpenCV, a random
stream), the critic's replay buffer, the critic warm-up's uniform actions.
"""

from __future__ import annotations

import torch
from tensordict import TensorDict

from .models import pair

# what the host reads back after every iteration, in this order
STATS = ("loss_actor", "actor_pred_value", "loss_logits_penalty", "loss_critic", "critic_pred_value", "critic_target_value", "reward", "ou_norm", "action_ok", "unreachable")


def unsupported(trainer) -> str | None:
    """Why this run's actor-critic iteration cannot be a CUDA graph (None: it can)."""
    cfg = trainer.cfg.algorithm
    if trainer.device.type != "cuda":
        return "CUDA graphs need a CUDA device"
    if not trainer.env.writer.capturable:
        return "the camera path and servo noise run on the host"
    if trainer.replay is not None:
        return "the replay buffer samples on the host"
    if cfg.actor_critic.state not in ("generator", "dataset"):
        return f"unknown state source {cfg.actor_critic.state!r}"
    return None


class GraphedActorCritic:
    def __init__(self, trainer, capture: bool = True):
        """``capture=False`` runs the same body eagerly (the CPU test of this path)."""
        self.t, self.capture = trainer, capture
        t = trainer
        b, dev = t.batch, t.device
        self.from_dataset = t.cfg.algorithm.actor_critic.state == "dataset"
        # static inputs: every replay reads them, the host refills them in place
        self.index = torch.zeros(b, dtype=torch.long, device=dev)  # data set rows (state = data set image)
        self.labels = torch.zeros(b, dtype=torch.long, device=dev)
        self.z = torch.zeros(b, t.nets["generator"].noise_dim, device=dev) if not self.from_dataset else None
        self.noise = torch.zeros(b, t.action_dim, device=dev) if t.noise is not None else None
        self.graph: torch.cuda.CUDAGraph | None = None
        self.grads: dict[str, list[torch.Tensor]] = {}
        self.stats: torch.Tensor | None = None
        self.td: TensorDict | None = None

    # ---- the captured work: device only, no host synchronisation ----------------------------------
    def body(self) -> None:
        t = self.t
        with torch.no_grad():
            if self.from_dataset:
                state, labels = t.real[self.index], self.labels
            else:
                state, labels = t.nets["generator"](self.z, self.labels), self.labels
            td = TensorDict({"observation": state, "label": labels}, batch_size=[t.batch], device=t.device)
            t.modules["actor"](td)
            action = td["action"] if self.noise is None else (td["action"] + self.noise).clamp(0.0, 1.0)
            td["action"] = action
            written = t.env.writer.write(action, check=False)
            if t.uses_discriminator:
                reward = t.score(pair(state, written.image) if t.paired else written.image, labels)
            else:
                reward = t.env.reward_fn(state, written.image).float()
            td["next"] = TensorDict({"reward": reward, "written": written.image}, batch_size=[t.batch], device=t.device)
        actor = t.losses["actor"](td)
        actor_loss = sum(v for k, v in actor.items() if k.startswith("loss_"))
        critic = t.losses["critic"](td)
        actor_loss.backward()
        critic["loss_critic"].backward()
        zero = torch.zeros((), device=t.device)
        finite = torch.isfinite(action).all()
        values = {
            "loss_actor": actor["loss_actor"].detach(),  # the term alone, as the eager metric; the guard adds the penalty
            "actor_pred_value": actor["pred_value"],
            "loss_logits_penalty": actor.get("loss_logits_penalty", zero).detach(),
            "loss_critic": critic["loss_critic"].detach(),
            "critic_pred_value": critic["pred_value"],
            "critic_target_value": critic["target_value"],
            "reward": reward.mean(),
            "ou_norm": t.noise.state.norm() if t.noise is not None else zero,  # the process's state, as the eager metric
            "action_ok": (finite & (action >= 0).all() & (action <= 1).all()).float(),
            "unreachable": written.flagged.any().float(),
        }
        self.stats = torch.stack([values[k].float().reshape(()) for k in STATS])
        self.td = td

    def _zero_grads(self) -> None:
        for name in ("actor", "critic"):
            self.t.opt[name].zero_grad(set_to_none=True)

    def build(self) -> None:
        """Warm up on a side stream (as torch.cuda.graphs asks), then capture one iteration."""
        stream = torch.cuda.Stream(self.t.device)
        stream.wait_stream(torch.cuda.current_stream(self.t.device))
        with torch.cuda.stream(stream):
            for _ in range(3):  # the body writes gradients only; no optimiser step, no random draw
                self._zero_grads()
                self.body()
        torch.cuda.current_stream(self.t.device).wait_stream(stream)
        self._zero_grads()
        self.graph = torch.cuda.CUDAGraph()
        with torch.cuda.graph(self.graph):
            self.body()
        # the gradients the graph writes: re-attached before every step (another optimiser's
        # zero_grad(set_to_none=True) on a shared parameter would otherwise detach them)
        self.grads = {name: [p.grad for p in self._params(name)] for name in ("actor", "critic")}

    def _params(self, name: str) -> list[torch.Tensor]:
        return [p for g in self.t.opt[name].param_groups for p in g["params"]]

    # ---- one iteration ---------------------------------------------------------------------------
    def fill(self) -> None:
        """The iteration's random draws, from the trainer's generators, in the eager path's order."""
        t = self.t
        if self.from_dataset:
            idx = t._sample_index(t.batch)
            self.index.copy_(idx)
            self.labels.copy_(t.real_labels[idx])
        else:
            labels = t.sample_labels(t.batch)
            self.labels.copy_(labels)
            self.z.copy_(t.noise_batch(t.batch))
        if self.noise is not None:
            self.noise.copy_(t.noise.draw(self.noise.shape, self.noise.device))  # OU's (action,) broadcasts

    def run(self) -> dict[str, float]:
        """Fill, replay (or run) the body; the gradients are then in place for ``attach``."""
        if self.capture and self.graph is None:
            self.build()  # before any random draw, so a failed capture leaves the run's streams as they were
        self.fill()
        if not self.capture:
            self._zero_grads()
            self.body()
        else:
            self.graph.replay()
        return dict(zip(STATS, self.stats.tolist()))  # the one host read-back of the iteration

    def attach(self, name: str) -> None:
        """Point the parameters of ``name`` at the gradients the last run wrote."""
        if self.capture:
            for p, g in zip(self._params(name), self.grads[name]):
                p.grad = g

    def action(self) -> torch.Tensor:
        return self.td["action"]
