"""A run's state, all in one checkpoint: the learner's (every network and optimiser, the exploration
noise, the stop rule, the replay buffer and every random generator: the sampler's, torch's, CUDA's, the
env's servo and camera streams) and the progress's (phase, iterations, counters, history), so a killed
run resumes exactly where it stopped.
"""

from __future__ import annotations

from pathlib import Path

from omegaconf import OmegaConf

from calligraphy.core.checkpoint import CHECKPOINT, save_atomic
from calligraphy.core.run_files import POLICY
from calligraphy.learners.progress import RunProgress
from calligraphy.nets.policy import Policy


def state_of(learner, progress: RunProgress) -> dict:
    """The checkpoint's content for ``learner`` at ``progress`` (its generators as an iteration boundary
    leaves them: draws made ahead are given back first)."""
    learner.rewind_draws()
    return {
        "fingerprint": learner.fingerprint,
        "data_fingerprint": learner.data_fingerprint,
        "config": OmegaConf.to_container(learner.cfg, resolve=True),
        **progress.state_dict(),
        **learner.state_dict(),
    }


def restore(learner, state: dict) -> RunProgress:
    """``learner`` as ``state_of`` saw it (its parts already built); the progress it had."""
    learner.load_state_dict(state)
    return RunProgress.from_state(state)


def save(learner, progress: RunProgress, run_dir) -> Path:
    """The checkpoint, written atomically, and the policy artefact beside it."""
    run_dir = Path(run_dir)
    path = save_atomic(state_of(learner, progress), run_dir / CHECKPOINT)
    # the actor alone, for write.py and a real arm (calligraphy/nets/policy.py)
    Policy.save(learner, run_dir / POLICY, progress.iterations())
    progress.saved()
    return path
