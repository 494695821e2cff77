from calligraphy.config.limits import register as _register_limits
from calligraphy.config.schema import register as _register_schemas

_register_schemas()  # the config groups' typed schemas (calligraphy/config/schema.py), before any config is composed
_register_limits()  # write.py's limits group (calligraphy/config/limits.py)
