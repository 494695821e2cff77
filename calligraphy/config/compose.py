"""A config composed as train.py or write.py would compose it, from Python (the tools, the benchmarks,
the tests, the page), and the quoting their command lines give a value Hydra's grammar would refuse."""

from __future__ import annotations

import re

from hydra import compose, initialize_config_dir

from calligraphy.config.paths import CONF

UNQUOTED_TEXT = re.compile(r"^([\w.]+)=([^'\"].*)$")


def compose_config(overrides: list[str], name: str = "config"):
    """The Hydra config train.py (``name="config"``) or write.py (``name="write"``) would run with these overrides."""
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        return compose(name, overrides=overrides)


def quote_text_values(argv: list[str]) -> list[str]:
    """Hydra's override grammar takes no CJK characters unquoted, and reads ``a,b`` as a sweep: quote
    such values (a character, a text, a class name, a path; ``format=csv,svg``)."""
    out = []
    for arg in argv:
        m = UNQUOTED_TEXT.match(arg)
        quote = m and "'" not in m.group(2) and (not m.group(2).isascii() or (m.group(1) == "format" and "," in arg))
        out.append(f"{m.group(1)}='{m.group(2)}'" if quote else arg)
    return out
