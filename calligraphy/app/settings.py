"""The page's share of write.py's config, light enough for the command line to check before torch,
Warp and gradio load: which keys each write sets, and the config the page starts from."""

from __future__ import annotations

import math

from hydra.errors import HydraException
from omegaconf import DictConfig
from omegaconf.errors import OmegaConfBaseException

from calligraphy.config.compose import compose_config, quote_text_values

__all__ = [
    "BUILT_IN",
    "DEFAULT_TIME_LIMIT_S",
    "INPUT_KEYS",
    "PAGE_KEYS",
    "TIME_LIMIT_FLAG",
    "check_time_limit",
    "write_config",
]

BUILT_IN = "built-in"  # the writer the package ships: no checkpoint= given
# write.yaml's keys the page sets per request: the inputs, and two whose start value on the page is the
# config's (the method, a font collection's face); the rest (the time law, the device, ...) come from the
# command line that starts the page, as write.py's overrides
INPUT_KEYS = ("image", "character", "text", "font", "stroke", "checkpoint", "out")
PAGE_KEYS = (*INPUT_KEYS, "method", "font_index")
# The wall time one request may take, its worker killed past it (calligraphy.app.worker).  120 s: on
# the 2-core AMD EPYC CPU, shared (load 2.5 to 5), the longest writes a visitor plausibly asks for took
# 44 s (儒, 16 strokes, fitted to its image: method=fit) and 67 s (a text of 62 characters by oracle);
# four characters fitted took 111 s.  What only a stranger asks for, 64 characters fitted (half an
# hour), is stopped at two minutes instead of holding the page from the next visitors (one write at a
# time unless --concurrency).  The page's own, not WriteLimits' (calligraphy/config/limits.py): those
# bound what one write allocates and are checked inside it, by write.py too; a deadline is kept from
# outside the write, by the page alone.
DEFAULT_TIME_LIMIT_S = 120.0
TIME_LIMIT_FLAG = "--time-limit"  # the command line's name of it, which the refusal names


def write_config(overrides: list[str]) -> DictConfig:
    """write.py's config with these overrides, as Hydra composes it; a key given on the page for
    each write, or one Hydra cannot use, as a ValueError naming it."""
    for o in overrides:
        key = o.split("=", 1)[0].lstrip("+~")
        if key in INPUT_KEYS:
            raise ValueError(
                f"{key}= is given on the page for each write, not when it starts (--run offers a run folder)"
            )
    try:
        return compose_config(quote_text_values(overrides), name="write")
    except (HydraException, OmegaConfBaseException) as e:
        raise ValueError(f"{str(e).splitlines()[0]} (the keys and values are conf/write.yaml's)") from None


def check_time_limit(seconds) -> float:
    """The time limit as a finite number of seconds > 0, else a ValueError naming the flag."""
    if isinstance(seconds, bool) or not isinstance(seconds, (int, float)) or not 0 < seconds < math.inf:
        raise ValueError(f"{TIME_LIMIT_FLAG} must be a number of seconds > 0, got {seconds!r}")
    return float(seconds)
