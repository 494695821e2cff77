"""The settings a checkpoint's tensors depend on: two configs that agree on these can share weights."""

from __future__ import annotations

from calligraphy.config.schema import STOCK_ALGORITHMS
from calligraphy.config.values import plain


def structure_of(cfg) -> dict:
    """The settings the checkpoint's tensors depend on (see checkpoint.fingerprint)."""
    c = plain(cfg)
    return {
        "model": c["model"],
        "classes": c["data"]["classes"],
        "resolution": c["robot"]["resolution"],
        "n_waypoints": c["robot"]["n_waypoints"],
        "method": c["algorithm"]["name"],
        "reward": c["algorithm"]["actor_critic"]["reward"],  # a paired reward changes D's input
        # the pathwise learner's reward may pair D's input too (only its runs carry the key, so the
        # fingerprints of every other run stay as they were)
        **({"pathwise_reward": c["algorithm"]["pathwise"]["reward"]} if c["algorithm"]["name"] == "pathwise" else {}),
        # a stock algorithm's networks read K steps, and its reward may be a discriminator (only its runs carry the key)
        **(
            {"env": {k: c["env"][k] for k in ("sub_actions", "reward")}}
            if c["algorithm"]["name"] in STOCK_ALGORITHMS
            else {}
        ),
    }
