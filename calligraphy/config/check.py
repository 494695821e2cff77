"""The training config's values checked before anything is built or written: one line per problem.

Hydra checks that keys exist; this checks what their values must be (types, ranges, and the bounds
that keep a typo from asking for unbounded memory), so a bad value is ``error: ...`` from train.py,
not a traceback from deep inside the trainer after the run folder was made.
"""

from __future__ import annotations

import math
from functools import lru_cache
from pathlib import Path

from omegaconf import OmegaConf
from omegaconf.errors import OmegaConfBaseException

from calligraphy.config.schema import SCHEMAS, STOCK_ALGORITHMS

# the largest settings a run may ask for: far above any real run, low enough that a typo (an extra
# zero or three) is refused before it allocates gigabytes
MAX_BATCH = 65536
MAX_SAMPLES_PER_CLASS = 100_000
MAX_RESOLUTION = 512


class ConfigError(ValueError):
    """A config value a run cannot use, named with what it must be."""


def _int(cfg, key: str, low: int, high: int | None = None) -> None:
    value = OmegaConf.select(cfg, key)
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigError(f"{key} must be an integer, got {value!r}")
    if value < low or (high is not None and value > high):
        bound = f"between {low} and {high}" if high is not None else f">= {low}"
        raise ConfigError(f"{key} must be {bound}, got {value}")


def _positive(cfg, key: str, allow_none: bool = False) -> None:
    value = OmegaConf.select(cfg, key)
    if value is None and allow_none:
        return
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value) and value > 0
    if not ok:
        raise ConfigError(f"{key} must be a number > 0{' or null' if allow_none else ''}, got {value!r}")


def check_schema(cfg) -> None:
    """Every key of the typed groups (calligraphy/config/schema.py) is one of the schema's, with its type.  Hydra
    checks each override as it composes, but lets ``+key=value`` add a key; a run never reads such a key,
    so it is refused here rather than ignored."""
    for group in SCHEMAS:
        try:
            OmegaConf.merge(_structured(group), OmegaConf.to_container(cfg[group], resolve=False))
        except OmegaConfBaseException as e:
            what = str(e).splitlines()[0]
            key = getattr(e, "full_key", None)
            raise ConfigError(f"{group}.{key}: {what}" if key else f"{group}: {what}") from None


@lru_cache(maxsize=None)
def _structured(group: str):
    """The group's schema as a config, made once: from its dataclass it takes as long as the merge (50 ms a
    check, and a run is checked twice); OmegaConf.merge copies its first config, never changes it."""
    return OmegaConf.structured(SCHEMAS[group])


ENV_REWARDS = ("iou", "cosine", "discriminator")
TIMINGS = ("terminal", "dense", "per_step")


def check_env(cfg) -> None:
    """``env``: K a divisor of the stroke's waypoints; a reward and its timing for TorchRL's algorithms, none
    for the paper's learners (they write in one step and take algorithm.actor_critic.reward)."""
    n, name = cfg.robot.n_waypoints, cfg.algorithm.name
    _int(cfg, "env.sub_actions", 1, n)
    k, reward = cfg.env.sub_actions, cfg.env.reward
    if n % k:
        divisors = [d for d in range(1, n + 1) if n % d == 0]
        raise ConfigError(
            f"env.sub_actions={k} must divide robot.n_waypoints={n} (every step adds as many): one of {divisors}"
        )
    if cfg.env.timing not in TIMINGS:
        raise ConfigError(f"env.timing must be one of {TIMINGS}, got {cfg.env.timing!r}")
    if name not in STOCK_ALGORITHMS:
        if k != 1 or reward is not None or cfg.env.timing != "terminal":
            raise ConfigError(
                f"algorithm={name} writes a stroke in one step with algorithm.actor_critic.reward: env.sub_actions, "
                f"env.reward and env.timing are for algorithm={'|'.join(STOCK_ALGORITHMS)} (keep env=single_step)"
            )
        return
    if reward not in ENV_REWARDS:
        raise ConfigError(
            f"algorithm={name} needs env.reward, one of {ENV_REWARDS} (e.g. env=dense_fidelity or env=subaction_gan), got {reward!r}"
        )
    for other in STOCK_ALGORITHMS:
        if other != name and OmegaConf.select(cfg, f"algorithm.stock.{other}") is not None:
            raise ConfigError(f"algorithm.stock.{other} is set but algorithm={name} would ignore it")
    s = "algorithm.stock."
    _int(cfg, s + "episodes_per_batch", 1)
    off_policy = cfg.algorithm.stock.off_policy
    if name == "ppo":
        given = [key for key, value in off_policy.items() if value is not None]
        if given:
            raise ConfigError(
                f"algorithm.stock.off_policy.{given[0]} is set but algorithm=ppo would ignore it "
                "(PPO keeps no replay buffer or target networks)"
            )
    else:
        for key, low in (("buffer_size", 1), ("init_random_frames", 0), ("updates_per_step", 0)):
            _int(cfg, s + "off_policy." + key, low)
        _positive(cfg, s + "off_policy.tau")
    _int(cfg, s + "sample_size", 1, MAX_BATCH)
    _int(cfg, s + "hidden", 1, 65536)
    _int(cfg, s + "discriminator_steps", 0)
    if cfg.algorithm.stock.partial_strokes not in ("oracle", "fit"):
        raise ConfigError(
            f"algorithm.stock.partial_strokes must be oracle or fit, got {cfg.algorithm.stock.partial_strokes!r}"
        )


def check_config(cfg, schema: bool = True) -> None:
    """Raise ConfigError for the first value a run cannot use.  ``schema=False`` (a resumed run's own
    config, which may hold keys of the code of its time) skips ``check_schema``."""
    if schema:
        check_schema(cfg)
    _int(cfg, "seed", 0, 2**63 - 1)
    _int(cfg, "algorithm.batch_size", 1, MAX_BATCH)
    _int(cfg, "algorithm.actor_critic.max_iterations", 0)
    _int(cfg, "algorithm.gan.pretrain_iterations", 0)
    _positive(cfg, "algorithm.lr")
    for net in ("actor", "critic", "generator", "discriminator"):
        _positive(cfg, f"algorithm.{net}_lr", allow_none=True)
    _int(cfg, "run.log_every", 1)
    every = cfg.run.status_every_s
    if isinstance(every, bool) or not isinstance(every, (int, float)) or not every >= 0:
        raise ConfigError(f"run.status_every_s must be a number of seconds >= 0, got {every!r}")
    _int(cfg, "run.checkpoint_every", 0)
    _int(cfg, "run.images_every", 0)
    _int(cfg, "eval.samples_per_class", 1, MAX_SAMPLES_PER_CLASS)
    _int(cfg, "robot.resolution", 8, MAX_RESOLUTION)
    check_env(cfg)
    folder = cfg.data.folder
    if folder:
        if not Path(str(folder)).is_dir():
            raise ConfigError(f"data.folder={folder}: no such folder (one sub-folder of images per stroke class)")
    fraction = cfg.run.gpu_memory_fraction
    number = isinstance(fraction, (int, float)) and not isinstance(fraction, bool)
    if fraction not in (None, "auto") and not (number and 0 < fraction <= 1):
        raise ConfigError(f"run.gpu_memory_fraction must be a number in (0, 1], auto or null, got {fraction!r}")
    for key in ("overwrite", "run.flush_denormal"):
        value = OmegaConf.select(cfg, key, default=False)
        if not isinstance(value, bool):
            raise ConfigError(f"{key} must be true or false, got {value!r}")
    from calligraphy.config.values import make_device  # noqa: PLC0415 (torch: 3 s; every value above answers before it loads)

    device = cfg.device
    try:
        make_device(str(device))
    except (ValueError, RuntimeError) as e:
        raise ConfigError(f"device={device!r}: {str(e).splitlines()[0]} (expected auto, cpu, cuda or cuda:N)") from None
