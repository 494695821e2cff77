"""The page's share of write.py's config, light enough for the command line to check before torch,
Warp and gradio load: which keys each write sets, and the config the page starts from."""

from __future__ import annotations

from hydra.errors import HydraException
from omegaconf import DictConfig
from omegaconf.errors import OmegaConfBaseException

from calligraphy.config.compose import compose_config, quote_text_values

__all__ = ["BUILT_IN", "INPUT_KEYS", "PAGE_KEYS", "write_config"]

BUILT_IN = "built-in"  # the writer the package ships: no checkpoint= given
# write.yaml's keys the page sets per request: the inputs, and two whose start value on the page is the
# config's (the method, a font collection's face); the rest (the time law, the device, ...) come from the
# command line that starts the page, as write.py's overrides
INPUT_KEYS = ("image", "character", "text", "font", "stroke", "checkpoint", "out")
PAGE_KEYS = (*INPUT_KEYS, "method", "font_index")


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
