"""A config composed as train.py would compose it, from Python (the tools, the benchmarks, the tests)."""

from __future__ import annotations

from hydra import compose, initialize_config_dir

from calligraphy.config.paths import CONF


def compose_config(overrides: list[str]):
    """The Hydra config train.py would run with these overrides."""
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        return compose("config", overrides=overrides)
