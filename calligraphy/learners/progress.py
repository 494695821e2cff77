"""How far a run has got: its phase, iteration counts, stop reason, step counts, metrics and history.

The loop (calligraphy/run/loop.py) owns one ``RunProgress`` per run and passes it to the learner's
iterations, which record their steps and metrics into it through its methods; the checkpoint holds its
``state_dict`` beside the learner's (calligraphy/run/state.py), under the keys a checkpoint has always had.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

# the settings a NaN is usually cured by: every one a key of conf/algorithm/*.yaml
NAN_HINT = (
    "resume with a lower learning rate, e.g. resume=RUN algorithm.lr=0.0001 (or the network's own: "
    "algorithm.actor_lr, algorithm.critic_lr, algorithm.generator_lr, algorithm.discriminator_lr)"
)


class NonFiniteLossError(RuntimeError):
    """A loss or the actions became NaN or infinite; the run stopped before anything was saved on them,
    and its checkpoint (written before the bad iteration) is its last good state."""

    def naming(self, checkpoint: Path, saved_at: str | None) -> NonFiniteLossError:
        """The same error, saying which checkpoint is the last good state and what cures a NaN."""
        return NonFiniteLossError(
            f"{self}; the run stopped there and saved nothing after it: its last good state is the checkpoint "
            f"{checkpoint} ({saved_at or 'not saved yet'}): {NAN_HINT}"
        )


PHASES = ("gan", "actor_critic", "done")


@dataclass
class RunProgress:
    phase: str = "gan"
    gan_iteration: int = 0
    ac_iteration: int = 0
    stopped_by: str | None = None
    last_critic_loss: float = math.nan  # the last critic step's loss: what the stop rule judges
    counts: Counter = field(default_factory=Counter)  # optimiser steps per network, discriminator refreshes
    metrics: dict[str, float] = field(default_factory=dict)  # the last value of each
    history: list[dict] = field(default_factory=list)  # (phase, iteration, metrics) at every log point
    actor_at_start: dict | None = None  # the untrained actor, kept for the evaluation's "start"
    saved_at: str | None = None  # where the last checkpoint was written (not saved with it)

    # ---- where the run is ----------------------------------------------------------------------------
    def where(self) -> str:
        """Where the run is: ``gan iteration 12`` or ``actor-critic iteration 3000 (done)``."""
        if self.phase == "gan":
            return f"gan iteration {self.gan_iteration}"
        return f"actor-critic iteration {self.ac_iteration}" + (" (done)" if self.phase == "done" else "")

    def next_iteration(self) -> str:
        """The iteration being made: ``gan iteration 3`` while ``gan_iteration`` is 2."""
        if self.phase == "gan":
            return f"gan iteration {self.gan_iteration + 1}"
        return f"actor_critic iteration {self.ac_iteration + 1}"

    @property
    def step(self) -> int:
        """The logger's step: iterations of both phases."""
        return self.gan_iteration + self.ac_iteration

    def iterations(self) -> dict[str, int]:
        return {"gan": self.gan_iteration, "actor_critic": self.ac_iteration}

    # ---- what an iteration records -------------------------------------------------------------------
    def nonfinite(self, what: str) -> NonFiniteLossError:
        """The NaN guard's error for the iteration being made (the loop adds the checkpoint it stopped at)."""
        return NonFiniteLossError(f"{what} at {self.next_iteration()}")

    def record(self, name: str, values: dict[str, float], steps: int = 1) -> None:
        """``steps`` optimiser steps of ``name`` counted, and their metrics (``loss_*`` under their own name)."""
        self.counts[name] += steps
        for k, v in values.items():
            self.metrics[f"train/{name}_{k}" if not k.startswith("loss_") else f"train/{k}"] = v

    def count(self, name: str) -> None:
        self.counts[name] += 1

    def note(self, **values: float) -> None:
        """Metrics by their name under ``train/``."""
        for k, v in values.items():
            self.metrics[f"train/{k}"] = v

    def critic_stepped(self, loss: float) -> None:
        self.last_critic_loss = loss

    # ---- the loop's changes --------------------------------------------------------------------------
    def gan_done(self) -> None:
        self.gan_iteration += 1

    def ac_done(self) -> None:
        self.ac_iteration += 1

    def start_actor_critic(self, actor_state: dict) -> None:
        self.phase, self.actor_at_start = "actor_critic", {k: v.detach().clone() for k, v in actor_state.items()}

    def finish(self, stopped_by: str) -> None:
        self.phase, self.stopped_by = "done", stopped_by

    def log_point(self, iteration: int, ms_per_iteration: float) -> dict:
        """The metric row of a log point, kept in the history; returned for the logger."""
        self.metrics["time/iteration_ms"] = ms_per_iteration
        self.history.append({"phase": self.phase, "iteration": iteration, **self.metrics})
        return dict(self.metrics)

    def saved(self) -> None:
        self.saved_at = self.where()

    # ---- the checkpoint ------------------------------------------------------------------------------
    def state_dict(self) -> dict:
        return {
            "phase": self.phase,
            "gan_iteration": self.gan_iteration,
            "ac_iteration": self.ac_iteration,
            "stopped_by": self.stopped_by,
            "last_critic_loss": self.last_critic_loss,
            "counts": dict(self.counts),
            "history": self.history,
            "metrics": dict(self.metrics),
            "actor_at_start": self.actor_at_start,
        }

    def load_state_dict(self, state: dict) -> None:
        """The progress a checkpoint saved (extra keys, the learner's, are left alone); saved there."""
        if state["phase"] not in PHASES:
            raise ValueError(f"unknown phase {state['phase']!r} in the checkpoint; expected one of {PHASES}")
        self.phase, self.gan_iteration, self.ac_iteration = (
            state["phase"],
            state["gan_iteration"],
            state["ac_iteration"],
        )
        self.stopped_by, self.last_critic_loss = state["stopped_by"], state["last_critic_loss"]
        self.counts, self.history = Counter(state["counts"]), list(state["history"])
        self.metrics = dict(state.get("metrics", {}))
        self.actor_at_start = state.get("actor_at_start")
        self.saved_at = self.where()

    @classmethod
    def from_state(cls, state: dict) -> RunProgress:
        progress = cls()
        progress.load_state_dict(state)
        return progress
