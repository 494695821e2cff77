from calligraphy.config.schema import register as _register_schemas

_register_schemas()  # the config groups' typed schemas (calligraphy/config/schema.py), before any config is composed
