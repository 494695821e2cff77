"""``CalligraphyEnv``: the robot writing module as a batched, single-step TorchRL environment.

reset -> the state: a stroke image to write (``observation``) and its class (``label``), drawn from a
stroke source (the built-in data set by default) or given in the reset TensorDict (the paper's method
passes generator images, state = G(z)).  step(action) -> the image the robot wrote (``written``) and a
reward; done after one step.  The paper's reward is the discriminator's score, which changes during
training, so the learner usually scores ``written`` itself; the env's own reward is a plain image
similarity (Eq. 11's cosine by default), useful for the cosine-DDPG ablation and for sanity checks.
"""

from __future__ import annotations

from typing import Callable

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Binary, Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from envs.source import StrokeSource
from envs.writer import RobotWriter, WriterConfig


def cosine_similarity(state: torch.Tensor, written: torch.Tensor) -> torch.Tensor:
    """Eq. 11: cosine similarity of the flattened images, (B, 1, H, W) x2 -> (B, 1)."""
    a, b = state.flatten(1), written.flatten(1)
    return (torch.nn.functional.cosine_similarity(a, b, dim=1, eps=1e-8))[:, None]


def iou(state: torch.Tensor, written: torch.Tensor) -> torch.Tensor:
    """Intersection over union of binarised images, (B, 1, H, W) x2 -> (B, 1); two blanks score 1."""
    a, b = state.flatten(1) >= 0.5, written.flatten(1) >= 0.5
    inter = (a & b).sum(1).float()
    union = (a | b).sum(1).float()
    return torch.where(union > 0, inter / union.clamp_min(1), torch.ones_like(union))[:, None]


REWARDS: dict[str, Callable] = {"cosine": cosine_similarity, "iou": iou}


class CalligraphyEnv(EnvBase):
    """Batched single-step env: one stroke per batch element per episode.

    Args:
        batch_size: number of strokes written per step.
        device: "cpu" or "cuda" (Warp kernels run there too).
        writer: a ``WriterConfig`` (arm, brush, camera) or a ready ``RobotWriter``.
        source: a ``StrokeSource`` (the env knows no data set: the built-in one is
            ``calligraphy.data.StrokeDataset(split="train").as_source()``).
        reward: "cosine" (Eq. 11), "iou", or a callable ``(state, written) -> (B, 1)``.
        seed: seeds state sampling and servo noise.
    """

    def __init__(
        self,
        batch_size: int = 64,
        device: str | torch.device = "cpu",
        writer: WriterConfig | RobotWriter | None = None,
        source: StrokeSource | None = None,  # required; None only to name the problem
        reward: str | Callable = "cosine",
        seed: int | None = 0,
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
        if isinstance(reward, str):
            if reward not in REWARDS:
                raise ValueError(f"unknown reward {reward!r}; expected one of {sorted(REWARDS)} or a callable")
            reward = REWARDS[reward]
        self.reward_fn = reward
        self._images = self.source.images.to(self.device)
        self._labels = self.source.labels.to(self.device)
        n_classes = len(self.source.class_names)
        shape = (batch_size, 1, cfg.resolution, cfg.resolution)
        image_spec = Bounded(0.0, 1.0, shape=shape, dtype=torch.float32, device=self.device)
        self.observation_spec = Composite(
            observation=image_spec,
            written=image_spec.clone(),
            label=Categorical(n_classes, shape=(batch_size,), dtype=torch.long, device=self.device),
            # a target was out of reach and clamped (robot.on_unreachable=clamp)
            unreachable=Binary(n=1, shape=(batch_size, 1), dtype=torch.bool, device=self.device),
            shape=self.batch_size,
            device=self.device,
        )
        self.action_spec = Bounded(
            0.0, 1.0, shape=(batch_size, cfg.action_size), dtype=torch.float32, device=self.device
        )
        self.reward_spec = Unbounded(shape=(batch_size, 1), dtype=torch.float32, device=self.device)
        self._set_seed(seed)

    @property
    def class_names(self) -> tuple[str, ...]:
        return self.source.class_names

    def _set_seed(self, seed: int | None):
        seed = int(torch.empty((), dtype=torch.int64).random_().item()) if seed is None else int(seed)
        self._rng = torch.Generator(device="cpu").manual_seed(seed)
        # servo noise is drawn where the joints are
        self._noise_rng = torch.Generator(device=self.device).manual_seed(seed + 1)
        return seed

    def write(self, action: torch.Tensor, check: bool = True):
        """The robot writes ``action`` with this env's servo noise stream (``RobotWriter.write``)."""
        return self.writer.write(action, generator=self._noise_rng, check=check)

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
        return TensorDict(
            {
                "observation": obs,
                "label": label,
                "written": torch.zeros_like(obs),  # a clean board
                "unreachable": torch.zeros(b, 1, dtype=torch.bool, device=self.device),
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
                    f"({self.batch_size[0]}, {self.writer.config.action_size}) in [0, 1]; env.step(td)"
                )
        written = self.write(tensordict.get("action").to(self.device))
        obs = tensordict.get("observation")
        done = torch.ones(self.batch_size[0], 1, dtype=torch.bool, device=self.device)
        return TensorDict(
            {
                "observation": obs,
                "label": tensordict.get("label"),
                "written": written.image,
                "unreachable": written.flagged[:, None],
                "reward": self.reward_fn(obs, written.image).float(),
                "done": done,
                "terminated": done.clone(),
            },
            batch_size=self.batch_size,
            device=self.device,
        )
