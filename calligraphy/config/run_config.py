"""A run folder's config: read from its ``config.yaml``, checked to be one of train.py's, and brought
up to today's keys (every setting added to conf/ since, at the default the run's code behaved as)."""

from __future__ import annotations

import yaml
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from calligraphy.config.paths import CONF
from calligraphy.core.run_files import CONFIG, RunFolderError, check_run_folder


def load_config(folder):
    """The run's config.yaml, or a RunFolderError saying why it cannot be read."""
    folder = check_run_folder(folder)
    try:
        cfg = OmegaConf.load(folder / CONFIG)
    except (OSError, yaml.YAMLError, OmegaConfBaseException, UnicodeDecodeError) as e:
        raise RunFolderError(
            f"{folder / CONFIG} is corrupt or unreadable ({type(e).__name__}: {str(e).splitlines()[0]})"
        ) from None
    if not isinstance(cfg, DictConfig):
        raise RunFolderError(f"{folder / CONFIG} is not a config (a YAML mapping)")
    missing = [k for k in ("data", "robot", "model", "algorithm", "seed") if k not in cfg]
    if missing:
        raise RunFolderError(
            f"{folder / CONFIG} lacks the key{'s' if len(missing) > 1 else ''} {', '.join(missing)}: not a config of train.py"
        )
    return upgraded(cfg)


def default_config(algorithm: str = "paper"):
    """conf/'s defaults (config.yaml and its default groups, ``algorithm/<algorithm>.yaml``), unresolved."""
    conf = CONF

    def group(name: str, option: str):
        raw = OmegaConf.load(conf / name / f"{option}.yaml")
        # "schema" is the typed schema (calligraphy/config/schema.py), not a file: an old run's config may hold keys
        # since removed, and merges as it is
        parents = [
            group(name, d) for d in raw.pop("defaults", []) if isinstance(d, str) and d not in ("_self_", "schema")
        ]
        return OmegaConf.merge(*parents, raw)

    top = OmegaConf.load(conf / "config.yaml")
    for key in ("defaults", "hydra"):
        top.pop(key, None)
    parts = {"data": "default", "robot": "default", "env": "single_step", "model": "paper", "algorithm": algorithm}
    return OmegaConf.merge(top, {name: group(name, option) for name, option in parts.items()})


def upgraded(cfg):
    """A run's config with every setting added to conf/ since the run was made, at its default (the
    value the code of the run's time behaved as): one config shape for old and new run folders."""
    name = cfg.algorithm.get("name", "paper")  # a run folder from before algorithm.name existed
    conf = CONF / "algorithm"
    defaults = default_config(name if (conf / f"{name}.yaml").exists() else "paper")
    merged = OmegaConf.merge(defaults, cfg)
    return OmegaConf.create(OmegaConf.to_container(merged, resolve=False))
