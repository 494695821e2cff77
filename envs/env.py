"""``CalligraphyEnv``: the robot writing module as a batched TorchRL environment, a stroke in K sub-actions.

reset -> the state: a stroke image to write (``observation``) and its class (``label``), drawn from a
stroke source (the built-in data set by default) or given in the reset TensorDict (the paper's method
passes generator images, state = G(z)), a clean board (``written``) and step 0.  With ``sub_actions=1``
(the paper's single step) the action is the whole stroke's waypoints and the episode is one step.  With
``sub_actions=K`` each step's action is the next n/K of the stroke's n waypoints, continuing the brush
path from the last one given; the canvas after step t is what the robot writes along the spline through
the t * n/K waypoints given so far (``waypoints`` holds them), so the canvas after step K is exactly the
single-step env's writing of the whole stroke.  Done after K steps.

The reward (envs/rewards.py) is a score of the canvas (Eq. 11's cosine by default, IoU, or a
``StepScore`` such as a discriminator conditioned on the step), paid at the end (``terminal``), as its
change over each step (``dense``) or after every step (``per_step``).  The paper's reward is the
discriminator's score, which changes during training, so its learner scores ``written`` itself.
"""

from __future__ import annotations

from typing import Callable

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Binary, Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from envs.rewards import REWARDS, TIMINGS, StepScore, as_step_score, cosine_similarity, iou, timed_reward
from envs.source import StrokeSource
from envs.writer import RobotWriter, WriterConfig, check_action

__all__ = ["CalligraphyEnv", "REWARDS", "StepScore", "StrokeSource", "cosine_similarity", "iou"]


class CalligraphyEnv(EnvBase):
    """Batched env: one stroke per batch element per episode, written in ``sub_actions`` steps.

    Args:
        batch_size: number of strokes written per step.
        device: "cpu" or "cuda" (Warp kernels run there too).
        writer: a ``WriterConfig`` (arm, brush, camera) or a ready ``RobotWriter``.
        source: a ``StrokeSource`` (the env knows no data set: the built-in one is
            ``calligraphy.data.StrokeDataset(split="train").as_source()``).
        reward: "cosine" (Eq. 11), "iou", a callable ``(state, written) -> (B, 1)`` or a ``StepScore``.
        seed: seeds state sampling and servo noise.
        sub_actions: K, the steps a stroke is written in (a divisor of the writer's ``n_waypoints``).
        reward_timing: "terminal", "dense" or "per_step" (envs/rewards.py).
    """

    def __init__(
        self,
        batch_size: int = 64,
        device: str | torch.device = "cpu",
        writer: WriterConfig | RobotWriter | None = None,
        source: StrokeSource | None = None,  # required; None only to name the problem
        reward: str | Callable | StepScore = "cosine",
        seed: int | None = 0,
        sub_actions: int = 1,
        reward_timing: str = "terminal",
    ):
        if isinstance(batch_size, bool) or not isinstance(batch_size, int) or batch_size < 1:
            raise ValueError(f"batch_size must be an integer >= 1, got {batch_size!r}")
        device = torch.device(device)
        if device.type == "cuda" and not torch.cuda.is_available():
            raise ValueError(f"device={str(device)!r}, but torch sees no CUDA device: use device='cpu'")
        super().__init__(device=device, batch_size=torch.Size([batch_size]))
        self.writer = writer if isinstance(writer, RobotWriter) else RobotWriter(writer or WriterConfig())
        cfg = self.writer.config
        if not isinstance(source, StrokeSource):
            raise ValueError(
                f"source must be a StrokeSource (images and labels to draw states from), got {type(source).__name__}: "
                "e.g. source=calligraphy.data.StrokeDataset(split='train').as_source()"
            )
        self.source = source
        if self.source.images.shape[-1] != cfg.resolution or self.source.images.shape[-2] != cfg.resolution:
            raise ValueError(
                f"stroke images are {tuple(self.source.images.shape[-2:])} but the robot writes "
                f"{cfg.resolution}x{cfg.resolution}: use the same resolution"
            )
        self.score_fn = as_step_score(reward)
        if reward_timing not in TIMINGS:
            raise ValueError(f"unknown reward_timing {reward_timing!r}; expected one of {TIMINGS}")
        self.reward_timing = reward_timing
        n = cfg.n_waypoints
        if isinstance(sub_actions, bool) or not isinstance(sub_actions, int) or not 1 <= sub_actions <= n:
            raise ValueError(
                f"sub_actions must be an integer in [1, {n}] (the writer's n_waypoints), got {sub_actions!r}"
            )
        if n % sub_actions:
            raise ValueError(
                f"sub_actions={sub_actions} must divide the stroke's {n} waypoints (robot.n_waypoints), "
                f"so that every step adds as many: one of {[k for k in range(1, n + 1) if n % k == 0]}"
            )
        self.sub_actions, self.waypoints_per_step = sub_actions, n // sub_actions
        # the last step's index, made once: no host-to-device copy inside a CUDA graph (final_score)
        self._last_step = torch.full((1, 1), sub_actions, dtype=torch.int64, device=device)
        self._images = self.source.images.to(self.device)
        self._labels = self.source.labels.to(self.device)
        self._make_specs(batch_size, len(self.source.class_names))
        self._set_seed(seed)

    def _make_specs(self, batch_size: int, n_classes: int) -> None:
        cfg, n = self.writer.config, self.writer.config.n_waypoints
        shape = (batch_size, 1, cfg.resolution, cfg.resolution)
        image_spec = Bounded(0.0, 1.0, shape=shape, dtype=torch.float32, device=self.device)
        self.observation_spec = Composite(
            observation=image_spec,
            written=image_spec.clone(),
            label=Categorical(n_classes, shape=(batch_size,), dtype=torch.long, device=self.device),
            # a target was out of reach and clamped (robot.on_unreachable=clamp)
            unreachable=Binary(n=1, shape=(batch_size, 1), dtype=torch.bool, device=self.device),
            # steps taken (0 on the clean board), and the waypoints given so far (zeros after them)
            step=Bounded(0, self.sub_actions, shape=(batch_size, 1), dtype=torch.int64, device=self.device),
            waypoints=Bounded(0.0, 1.0, shape=(batch_size, n, 3), dtype=torch.float32, device=self.device),
            # the canvas's score (what the dense reward's next change starts from)
            score=Unbounded(shape=(batch_size, 1), dtype=torch.float32, device=self.device),
            shape=self.batch_size,
            device=self.device,
        )
        self.action_spec = Bounded(
            0.0, 1.0, shape=(batch_size, 3 * self.waypoints_per_step), dtype=torch.float32, device=self.device
        )
        self.reward_spec = Unbounded(shape=(batch_size, 1), dtype=torch.float32, device=self.device)

    @property
    def class_names(self) -> tuple[str, ...]:
        return self.source.class_names

    def _set_seed(self, seed: int | None):
        seed = int(torch.empty((), dtype=torch.int64).random_().item()) if seed is None else int(seed)
        self._rng = torch.Generator(device="cpu").manual_seed(seed)
        # servo noise is drawn where the joints are
        self._noise_rng = torch.Generator(device=self.device).manual_seed(seed + 1)
        return seed

    def write(self, action: torch.Tensor, check: bool = True, n_waypoints: int | None = None):
        """The robot writes ``action`` with this env's servo noise stream (``RobotWriter.write``)."""
        return self.writer.write(action, generator=self._noise_rng, check=check, n_waypoints=n_waypoints)

    def final_score(self, target: torch.Tensor, canvas: torch.Tensor, label: torch.Tensor) -> torch.Tensor:
        """The score of a finished stroke (step K): with one sub-action, the single-step reward of writing
        ``canvas`` for ``target`` (what the paper's actor-critic update pays, inside its CUDA graph)."""
        return self.score_fn(target, canvas, self._last_step.expand(len(target), 1), label).float()

    def rng_state(self) -> dict:
        """Every random state the env draws from: state sampling, the servo noise, the camera's sensor
        noise.  A checkpoint holds it, so a resumed run draws what the uninterrupted one would have."""
        camera = self.writer.camera
        return {
            "states": self._rng.get_state(),
            "servo": self._noise_rng.get_state(),
            "camera": None if camera is None else camera.rng.bit_generator.state,
        }

    def set_rng_state(self, state) -> None:
        if isinstance(state, torch.Tensor):  # a checkpoint from before the servo and camera states were kept
            self._rng.set_state(state)
            return
        self._rng.set_state(state["states"])
        self._noise_rng.set_state(state["servo"])
        if state["camera"] is not None and self.writer.camera is not None:
            self.writer.camera.rng.bit_generator.state = state["camera"]

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        b = self.batch_size[0]
        if tensordict is not None and "observation" in tensordict.keys():
            obs = tensordict.get("observation").to(self.device).float()
            if obs.shape != (b, 1, *obs.shape[-2:]) or obs.shape[-1] != self.writer.config.resolution:
                raise ValueError(
                    f"given observation must be {tuple(self.observation_spec['observation'].shape)}, got {tuple(obs.shape)}"
                )
            label = tensordict.get("label", None)
            label = (
                torch.zeros(b, dtype=torch.long, device=self.device) if label is None else label.to(self.device).long()
            )
        else:
            idx = torch.randint(len(self._images), (b,), generator=self._rng).to(self.device)
            obs, label = self._images[idx], self._labels[idx]
        blank, step = torch.zeros_like(obs), torch.zeros(b, 1, dtype=torch.int64, device=self.device)
        return TensorDict(
            {
                "observation": obs,
                "label": label,
                "written": blank,  # a clean board
                "unreachable": torch.zeros(b, 1, dtype=torch.bool, device=self.device),
                "step": step,
                "waypoints": torch.zeros(b, self.writer.config.n_waypoints, 3, device=self.device),
                "score": self.score_fn(obs, blank, step, label).float(),
            },
            batch_size=self.batch_size,
            device=self.device,
        )

    def rand_step(self, tensordict: TensorDictBase | None = None) -> TensorDictBase:
        """A random action from the action spec, on a fresh reset when no state is given."""
        return super().rand_step(self.reset() if tensordict is None else tensordict)

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        for key in ("observation", "action"):
            if key not in tensordict.keys():
                raise ValueError(
                    f"step needs {key!r} in the tensordict: td = env.reset(); td['action'] = actions "
                    f"({self.batch_size[0]}, {self.action_spec.shape[-1]}) in [0, 1]; env.step(td)"
                )
        b, m = self.batch_size[0], self.waypoints_per_step
        action = tensordict.get("action").to(self.device)
        check_action(action, m)
        step = tensordict.get("step", None)
        t = 0 if step is None else int(step.max())  # the batch's episodes run in lockstep
        if t >= self.sub_actions:
            raise ValueError(f"the episode ended after {self.sub_actions} steps: reset the env before stepping again")
        waypoints = tensordict.get("waypoints", None)
        waypoints = torch.zeros(b, m * self.sub_actions, 3, device=self.device) if waypoints is None else waypoints
        waypoints = waypoints.clone()
        waypoints[:, t * m : (t + 1) * m] = action.reshape(b, m, 3)
        given = (t + 1) * m
        written = self.write(waypoints[:, :given].reshape(b, 3 * given), n_waypoints=given)
        obs, label = tensordict.get("observation"), tensordict.get("label")
        step = torch.full((b, 1), t + 1, dtype=torch.int64, device=self.device)
        score = self.score_fn(obs, written.image, step, label).float()
        previous = tensordict.get("score", torch.zeros_like(score))
        unreachable = written.flagged[:, None] | tensordict.get(
            "unreachable", torch.zeros_like(written.flagged[:, None])
        )
        done = torch.full((b, 1), t + 1 == self.sub_actions, dtype=torch.bool, device=self.device)
        return TensorDict(
            {
                "observation": obs,
                "label": label,
                "written": written.image,
                "unreachable": unreachable,
                "step": step,
                "waypoints": waypoints,
                "score": score,
                "reward": timed_reward(self.reward_timing, score, previous, t + 1 == self.sub_actions),
                "done": done,
                "terminated": done.clone(),
            },
            batch_size=self.batch_size,
            device=self.device,
        )
