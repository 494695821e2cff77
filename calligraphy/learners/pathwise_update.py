"""One iteration of the learners that use the writer's gradient, written once (``algorithm=pathwise``,
``algorithm=supervised``; calligraphy/learners/pathwise.py).

As the paper's updates (calligraphy/learn/ac_update.py), each takes a TensorDict of the iteration's
random draws, made on the host from the run's generator in the order the eager iteration drew them (the
states' rows or G's labels and noise, the augmented or self-written strokes and their targets, then for
each of D's steps its real strokes and fakes), does the rest on the device (the actor's step through the
writer, D's steps on the robot's writing) and returns its losses and flags, read back at once.  On the
CPU it runs as it is; on a GPU it is a CUDA graph where the writer allows (calligraphy/learn/capture.py).
The NaN guard reads the flags after the steps: a non-finite loss raises before anything is saved.
"""

from __future__ import annotations

import torch
from tensordict import TensorDict

from calligraphy.learn.capture import CapturedUpdate, cuda_graph_mode, discriminator_step, optimizer_step, read_back
from calligraphy.nets.models import pair


class PathwiseUpdate:
    """The actor's step up the reward through the writer, then D's ``d_steps`` of Eq. 7 on what it wrote."""

    def __init__(self, learner, unsupported: str | None):
        t = self.t = learner
        self.d_steps = int(t.cfg.algorithm.pathwise.d_steps) if t.uses_discriminator else 0
        self.run = CapturedUpdate(self.body, unsupported, t.device, cuda_graph_mode(t.cfg) == "true")
        # the next iteration's draws, made while the device runs this one, and the generator's state before them
        self.ahead: tuple[torch.Tensor, TensorDict] | None = None

    @property
    def graph_note(self) -> str:
        return self.run.graph_note

    # ---- the host's part: the random draws, in the eager order --------------------------------------
    def draws(self) -> tuple[TensorDict, torch.Tensor]:
        """(the draws on the device, the states' labels on the host)."""
        t, s = self.t, self.t.sampler
        d, labels = t.state_draws()
        for i in range(self.d_steps):
            d[f"d{i}"] = TensorDict(
                {"real": s.index_of_class(labels), **s.fake_draws(labels)}, batch_size=[], device=t.device
            )
        td = TensorDict(d, batch_size=[])
        if t.device.type == "cuda":  # pinned and not waited for: a copy from pageable memory waits for the device
            return td.apply(lambda x: x.pin_memory() if x.device.type == "cpu" else x).to(
                t.device, non_blocking=True
            ), labels
        return td.to(t.device), labels

    def __call__(self, chamfer_weight: float | None) -> dict[str, float]:
        """One iteration: draw (or take the draws made ahead), run (captured or not), draw the next
        iteration's while the device runs this one, read back.  ``chamfer_weight``: the fidelity reward's
        chamfer weight this iteration (None: the reward has none)."""
        if self.ahead is None:
            draws, _ = self.draws()
        else:
            draws, self.ahead = self.ahead[1], None
        if chamfer_weight is not None:
            draws["chamfer_weight"] = torch.full((self.t.batch,), chamfer_weight, device=self.t.device)
        out = self.run(draws, chamfer=bool(chamfer_weight))
        before = self.t.sampler.rng.get_state()
        self.ahead = (before, self.draws()[0])
        return read_back(out)

    def rewind_draws(self) -> None:
        """The draws made ahead forgotten and the generator put back where they began: the next iteration
        draws the same values, and whatever draws or saves the generator first sees today's stream."""
        if self.ahead is not None:
            self.t.sampler.rng.set_state(self.ahead[0])
            self.ahead = None

    # ---- the device's part ---------------------------------------------------------------------------
    def body(self, td: TensorDict, chamfer: bool) -> TensorDict:
        t = self.t
        for name in ("actor", "discriminator"):  # fresh gradients (allocated in the graph's pool when captured)
            if name in t.opt:
                t.opt[name].zero_grad(set_to_none=True)
        batch = t.states_of(td)
        if "chamfer_weight" in td.keys():
            t.fidelity_reward.use_chamfer(chamfer)
            batch["chamfer_weight"] = td["chamfer_weight"]
        out = t.losses["actor"](batch)
        written = out.pop("written")  # what the actor wrote before its step: D's fakes (Eq. 7)
        finite = {"actor": torch.isfinite(optimizer_step(t.opt["actor"], out)).float()}
        if "skeleton_settled" in batch.keys():  # the varied states' thinning ran to its end (read with the rest)
            finite["states"] = batch["skeleton_settled"].all().float()
        values = {"actor": out.detach()}
        states, labels = batch["observation"], batch["label"]
        fake = (pair(states, written) if t.paired else written).detach()
        for i in range(self.d_steps):
            draw = td[f"d{i}"]
            d_td = TensorDict(
                {
                    "real": t.sampler.real_pairs(t.sampler.images[draw["real"]]),
                    "generated": t.sampler.fakes_from(labels, draw),
                    "written": fake,
                    "label": labels,
                },
                batch_size=[t.batch],
            )
            mixed, plain_loss = t.losses["discriminator_mixed"], t.losses["discriminator"]
            discriminator_step(mixed, t.opt["discriminator"], d_td, finite, values, clip=plain_loss)
        return TensorDict({**values, "finite": finite}, batch_size=[])


class SupervisedUpdate:
    """Behaviour cloning: the actor's step towards the fitted waypoints of a batch of training strokes."""

    def __init__(self, learner, unsupported: str | None):
        t = self.t = learner
        self.run = CapturedUpdate(self.body, unsupported, t.device, cuda_graph_mode(t.cfg) == "true")

    @property
    def graph_note(self) -> str:
        return self.run.graph_note

    def __call__(self) -> dict[str, float]:
        t = self.t
        draws = TensorDict({"index": t.sampler.sample_index(t.batch)}, batch_size=[], device=t.device)
        return read_back(self.run(draws))

    def body(self, td: TensorDict) -> TensorDict:
        t = self.t
        t.opt["actor"].zero_grad(set_to_none=True)
        idx = td["index"]
        batch = TensorDict(
            {"observation": t.sampler.images[idx], "label": t.sampler.labels[idx], "target_action": t.fitted[idx]},
            batch_size=[t.batch],
        )
        out = t.losses["actor"](batch)
        finite = torch.isfinite(optimizer_step(t.opt["actor"], out)).float()
        return TensorDict({"actor": out.detach(), "finite": {"actor": finite}}, batch_size=[])
