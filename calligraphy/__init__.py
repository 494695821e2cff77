from calligraphy.config.limits import register as _register_limits
from calligraphy.config.schema import register as _register_schemas

_register_schemas()  # the config groups' typed schemas (calligraphy/config/schema.py), before any config is composed
_register_limits()  # write.py's limits group (calligraphy/config/limits.py)

__all__ = ["load_policy"]


def __getattr__(name: str):
    """``from calligraphy import load_policy`` (calligraphy/nets/writers.py), loaded on first use: it
    imports torch and the networks (about 2 s), which ``import calligraphy`` alone (write.py's argument
    checks, the run listing) does not pay."""
    if name == "load_policy":
        from calligraphy.nets.writers import load_policy  # noqa: PLC0415 (torch and the networks: 2 s, see above)

        return load_policy
    raise AttributeError(f"module 'calligraphy' has no attribute {name!r}")
