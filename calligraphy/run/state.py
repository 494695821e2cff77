"""A run's state, all in one checkpoint: every network and optimiser, the exploration noise, the stop
rule, the counters and history, the replay buffer and every random generator (the sampler's, torch's,
CUDA's, the env's servo and camera streams), so a killed run resumes exactly where it stopped.
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import torch
from omegaconf import OmegaConf

from calligraphy.config.values import plain
from calligraphy.core.checkpoint import CHECKPOINT, save_atomic
from calligraphy.core.run_files import POLICY
from calligraphy.learn import factory
from calligraphy.nets.policy import Policy


def state_of(t) -> dict:
    """The checkpoint's content for trainer ``t``."""
    rng = {"data": t.sampler.rng.get_state(), "torch": torch.get_rng_state(), "env": t.env.rng_state()}
    if t.device.type == "cuda":
        rng["cuda"] = torch.cuda.get_rng_state(t.device)
    return {
        "fingerprint": t.fingerprint,
        "data_fingerprint": t.data_fingerprint,
        "config": OmegaConf.to_container(t.cfg, resolve=True),
        "phase": t.phase,
        "gan_iteration": t.gan_iteration,
        "ac_iteration": t.ac_iteration,
        "stopped_by": t.stopped_by,
        "last_critic_loss": t.last_critic_loss,
        "models": {k: v.state_dict() for k, v in t.nets.items()},
        "optimizers": {k: v.state_dict() for k, v in t.opt.items()},
        "noise": None if t.noise is None else {"buffers": t.noise.state_dict(), **t.noise.state_dict_extra()},
        "stop_rule": t.stop_rule.state_dict(),
        "counts": dict(t.counts),
        "rng": rng,
        "history": t.history,
        "metrics": dict(t.metrics),  # the last value of each, logged again at every log point
        "actor_at_start": t.actor_at_start,
        "replay": None if t.replay is None else t.replay.state_dict(),
    }


def restore(t, state: dict) -> None:
    """Trainer ``t`` as ``state_of`` saw it (its networks and optimisers already built)."""
    for k, net in t.nets.items():
        net.load_state_dict(state["models"][k])
    a = plain(t.cfg.algorithm)
    for k, opt in t.opt.items():
        factory.load_optimizer(opt, state["optimizers"][k])
        for group in opt.param_groups:  # the config's rates, not the checkpoint's: resume=RUN algorithm.lr=... applies
            group["lr"], group["betas"] = a[f"{k}_lr"] or a["lr"], tuple(a["adam_betas"])
    if t.noise is not None and state["noise"] is not None:
        t.noise.load_state_dict(state["noise"]["buffers"])
        t.noise.load_state_dict_extra(state["noise"])
    t.stop_rule.load_state_dict(state["stop_rule"])
    t.phase, t.gan_iteration, t.ac_iteration = state["phase"], state["gan_iteration"], state["ac_iteration"]
    t.stopped_by, t.last_critic_loss = state["stopped_by"], state["last_critic_loss"]
    t.counts, t.history = Counter(state["counts"]), list(state["history"])
    t.metrics = dict(state.get("metrics", {}))
    t.actor_at_start = state.get("actor_at_start")
    if t.replay is not None and state.get("replay") is not None:
        t.replay.load_state_dict(state["replay"])
    t.sampler.rng.set_state(state["rng"]["data"])
    torch.set_rng_state(state["rng"]["torch"])
    t.env.set_rng_state(state["rng"]["env"])
    if "cuda" in state["rng"] and t.device.type == "cuda":
        torch.cuda.set_rng_state(state["rng"]["cuda"], t.device)
    t.saved_at = t.where()


def save(t) -> Path:
    """The checkpoint, written atomically, and the policy artefact beside it."""
    path = save_atomic(state_of(t), t.run_dir / CHECKPOINT)
    Policy.save(t, t.run_dir / POLICY)  # the actor alone, for write.py and a real arm (calligraphy/nets/policy.py)
    t.saved_at = t.where()
    return path
