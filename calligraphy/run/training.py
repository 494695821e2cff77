"""One training run: a new run or a resumed one, in its run folder (calligraphy/run/folder.py), with
logging, the Trainer, signals, and the evaluation at the end.

Everything that can be checked is checked before the folder is touched (the config's values, the
folder's owner and state, a resumed checkpoint against the folder's config and data); the Trainer is
built in memory; only then is the folder locked and written.
"""

from __future__ import annotations

import signal
import threading
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import torch
from hydra.core.hydra_config import HydraConfig
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.errors import HydraException
from omegaconf import DictConfig, OmegaConf

from calligraphy.config.check import ConfigError, check_config
from calligraphy.config.paths import CONF
from calligraphy.config.run_config import load_config, upgraded
from calligraphy.config.structure import structure_of
from calligraphy.config.values import make_device
from calligraphy.core.checkpoint import CHECKPOINT, CheckpointError, fingerprint, load_checkpoint, write_json_atomic
from calligraphy.core.run_files import CONFIG, SUMMARY, RunFolderError, check_run_folder, holds_run, remove_if_empty
from calligraphy.core.run_status import FolderLock, read_status, refuse_if_in_use, state_of, write_status
from calligraphy.learners.progress import NonFiniteLossError, RunProgress
from calligraphy.learners.registry import make_trainer
from calligraphy.run.evaluation import evaluate_run
from calligraphy.run.folder import append_log, move_aside, truncate_logs
from calligraphy.run.heartbeat import Heartbeat
from calligraphy.run.loggers import make_logger
from calligraphy.run.loop import TrainingInterrupted
from calligraphy.run.loop import run as run_loop
from calligraphy.run.state import restore
from calligraphy.run.state import save as save_state

# keys a resume may differ in from the checkpoint's config without being another run
OPERATIONAL = ("device", "resume", "overwrite", "run.progress")


class RunError(RuntimeError):
    """A run that cannot start or had to stop, with a message for the user."""


class RunInterrupted(RunError):
    """SIGINT/SIGTERM stopped the run at an iteration boundary; its checkpoint is saved."""

    def __init__(self, message: str, signum: int):
        super().__init__(message)
        self.signum = signum


# ---- resume ------------------------------------------------------------------------------------------
def _conf_groups() -> set[str]:
    conf = CONF
    return {p.name for p in conf.iterdir() if p.is_dir()} | {"sweep", "hydra"}


def apply_overrides(saved: DictConfig, overrides: list[str]) -> dict:
    """Apply the ``key=value`` overrides given with ``resume=`` to the run's config; {key: [old, new]}
    for each key whose value changes.  A config group cannot change: that would be another run."""

    try:
        parsed = OverridesParser.create().parse_overrides([o for o in overrides if not o.startswith("hydra.")])
    except HydraException as e:
        raise RunError(f"resume: {e}") from None
    groups, changes, missing = _conf_groups(), {}, object()
    for o in parsed:
        key = o.key_or_group
        if key in ("resume", "overwrite") or key.split(".")[0] == "hydra":
            continue
        if key == "experiment" and o.value() == saved.get("experiment"):
            continue  # +experiment=<the run's own>: names the run, changes nothing
        if key.split("/")[0] in groups and "." not in key:
            raise RunError(
                f"resume: {o.input_line} changes the config group {key!r}; a resumed run keeps its own "
                "groups (start a new run for another experiment, learner or budget)"
            )
        if o.is_delete():
            raise RunError(f"resume: {o.input_line}: a resumed run's keys cannot be deleted")
        old = OmegaConf.select(saved, key, default=missing)
        if old is missing and not o.is_add():
            raise RunError(f"resume: the run's config has no key {key!r} ({o.input_line})")
        new = o.value()
        OmegaConf.update(saved, key, new, merge=False, force_add=True)
        new = OmegaConf.select(saved, key)
        new = OmegaConf.to_container(new, resolve=True) if OmegaConf.is_config(new) else new
        old = (
            None if old is missing else (OmegaConf.to_container(old, resolve=True) if OmegaConf.is_config(old) else old)
        )
        if old != new:
            changes[key] = [old, new]
    return changes


def _flat(d, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict) and v:
            out.update(_flat(v, key + "."))
        else:
            out[key] = v
    return out


def config_differences(stored: dict, folder_cfg: dict, ignore=()) -> list[str]:
    """Keys whose values differ between a checkpoint's config and the run folder's."""
    a, b = _flat(stored), _flat(folder_cfg)
    skip = set(OPERATIONAL) | set(ignore)
    return sorted(k for k in set(a) | set(b) if k not in skip and a.get(k, "<absent>") != b.get(k, "<absent>"))


def resolve_resume(cfg: DictConfig, overrides: list[str] | None = None):
    """Validate a ``resume=<run folder>`` request before anything is written anywhere: (the run's
    config with the overrides applied, its folder, its checkpoint, the changed keys)."""
    value = cfg.resume
    if value is None or not str(value).strip():
        raise RunError(
            "resume= is empty: name the run folder to continue (resume=runs/<experiment>/.../<time>); "
            "to start a new run leave resume out"
        )
    if cfg.overwrite:
        raise RunError(
            "resume= and overwrite=true contradict each other: resume continues a run, overwrite starts afresh"
        )
    try:
        folder = check_run_folder(Path(str(value)), need=(CONFIG,))
        refuse_if_in_use(folder)
        saved = load_config(folder)
    except RunFolderError as e:
        raise RunError(f"resume: {e}") from None
    folder_cfg = OmegaConf.to_container(saved, resolve=True)
    changes = apply_overrides(saved, list(overrides or []))
    try:
        check_config(saved, schema=False)
        state = load_checkpoint(folder / CHECKPOINT, expect_fingerprint=fingerprint(structure_of(saved)))
    except (ConfigError, CheckpointError) as e:
        raise RunError(f"resume: {e}") from None
    except (KeyError, TypeError) as e:
        raise RunError(f"resume: {folder / CONFIG} lacks a setting the run needs ({e})") from None
    if isinstance(state.get("config"), dict):
        differ = config_differences(
            OmegaConf.to_container(upgraded(OmegaConf.create(state["config"])), resolve=True), folder_cfg
        )
        if differ:
            shown = ", ".join(
                f"{k} ({_flat(state['config']).get(k, '<absent>')!r} vs {_flat(folder_cfg).get(k, '<absent>')!r})"
                for k in differ[:8]
            )
            raise RunError(
                f"resume: the checkpoint in {folder} is not this folder's run: its config differs from {CONFIG} "
                f"in {shown}{' ...' if len(differ) > 8 else ''} (checkpoint vs folder)"
            )
    return saved, folder, state, changes


# ---- signals -----------------------------------------------------------------------------------------
@contextmanager
def stop_on_signals():
    """SIGINT/SIGTERM set a flag the trainer reads at its next iteration boundary; a second signal
    stops at once (KeyboardInterrupt).  ``asked`` holds the signals received."""
    asked: list[int] = []
    if threading.current_thread() is not threading.main_thread():
        yield asked
        return

    def handler(signum, frame):
        if asked:
            raise KeyboardInterrupt
        asked.append(signum)

    old = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield asked
    finally:
        for s, h in old.items():
            signal.signal(s, h)


# ---- the run -----------------------------------------------------------------------------------------
def _hydra_overrides() -> list[str]:

    try:
        return list(HydraConfig.get().overrides.task)
    except ValueError:  # not under Hydra (compose(), tests): no command-line overrides
        return []


def _build(cfg):
    try:
        return make_trainer(cfg)
    except (ValueError, FileNotFoundError, NotADirectoryError) as e:
        raise RunError(f"cannot start the run: {e}") from None


def gpu_share(fraction, launcher) -> float | None:
    """The share of the GPU's memory a run may take: a number as given; ``auto``: 0.95 / n_jobs when the
    run is one of several local joblib processes (``hydra/launcher=one_gpu``), else no cap."""
    if fraction != "auto":
        return None if fraction is None else float(fraction)
    target = str((launcher or {}).get("_target_", ""))
    n_jobs = int((launcher or {}).get("n_jobs", 1) or 1)
    return round(0.95 / n_jobs, 4) if "joblib" in target.lower() and n_jobs > 1 else None


def _cap_gpu_memory(cfg: DictConfig) -> None:
    """``run.gpu_memory_fraction``: the share of the GPU's memory this run may take, so that the runs of a
    sweep that share one GPU (``hydra/launcher=one_gpu``) cannot starve each other."""

    launcher = HydraConfig.get().launcher if HydraConfig.initialized() else None
    fraction = gpu_share(cfg.run.gpu_memory_fraction, launcher)
    if fraction is None:
        return

    cap_gpu_memory(float(fraction), make_device(str(cfg.device)))


def cap_gpu_memory(fraction: float, device) -> None:
    """Cap this process's CUDA allocator at ``fraction`` of ``device``'s memory (nothing on the CPU).
    torch wants the card's index: ``device=cuda`` and ``device=auto`` name no index, so the current card's
    is used, the one the run's tensors go to."""

    if device.type != "cuda":
        return
    index = device.index if device.index is not None else torch.cuda.current_device()
    torch.cuda.set_per_process_memory_fraction(fraction, index)


def _flush_denormals(cfg: DictConfig) -> None:
    """``run.flush_denormal``: denormal floats compute as zero on the CPU (x86 FTZ/DAZ, ARM FZ)."""
    if cfg.run.flush_denormal:
        if not torch.set_flush_denormal(True):
            raise RunError(
                "run.flush_denormal=true: this CPU cannot flush denormal floats (torch.set_flush_denormal refused)"
            )


def train(cfg: DictConfig, run_dir: Path, overrides: list[str] | None = None) -> dict:
    """Train into ``run_dir`` (or, with ``resume=``, continue that run in its own folder)."""
    run_dir = Path(run_dir)
    state, changes = None, {}
    if "resume" in cfg and cfg.resume is not None:
        cfg, run_dir, state, changes = resolve_resume(cfg, _hydra_overrides() if overrides is None else overrides)
    else:
        _check_new_run(cfg, run_dir)
    _cap_gpu_memory(cfg)
    _flush_denormals(cfg)
    trainer = _build(cfg)  # in memory: data, env, networks
    progress = RunProgress() if state is None else _restored(trainer, state, run_dir)
    lock = _lock(run_dir)
    logger = None
    try:
        resolved = OmegaConf.to_container(cfg, resolve=True)
        if state is None:
            resumes = _start_folder(cfg, trainer, progress, run_dir, resolved)
        else:
            resumes = _resume_folder(trainer, progress, run_dir, resolved, changes)
        write_status(run_dir, "running", where=progress.where(), resumes=resumes)
        try:
            logger = make_logger(cfg.logger, run_dir, resolved, name=f"{cfg.experiment}-seed{cfg.seed}")
        except (ValueError, ImportError) as e:  # an unknown logger.mode, a logger package not installed
            write_status(run_dir, "failed", where=progress.where(), reason=f"logger: {e}", resumes=resumes)
            raise RunError(f"logger: {e}") from None
        return _run(cfg, trainer, progress, Session(run_dir, logger, state is not None, resumes))
    finally:
        if logger is not None and hasattr(logger, "finish"):
            logger.finish()
        lock.release()


def _check_new_run(cfg: DictConfig, run_dir: Path) -> None:
    """A new run: its config is valid and its folder free (a run there continues with resume= or moves aside)."""
    try:
        check_config(cfg)
    except ConfigError as e:
        raise RunError(str(e)) from None
    try:
        refuse_if_in_use(run_dir)
    except RunFolderError as e:
        raise RunError(str(e)) from None
    if holds_run(run_dir) and not cfg.overwrite:
        raise RunError(
            f"{run_dir} already holds a run ({state_of(run_dir)}): continue it with resume={run_dir}, start "
            f"afresh with overwrite=true (its files move to {run_dir}/previous/<time>/), or choose another folder"
        )


def _restored(trainer, state: dict, run_dir: Path) -> RunProgress:
    """The learner as its checkpoint left it (on the same data); the run's progress there."""
    stored = state.get("data_fingerprint")
    if stored is not None and stored != trainer.data_fingerprint:
        raise RunError(
            f"resume: the training data differ from the checkpoint's (data fingerprint "
            f"{trainer.data_fingerprint}, checkpoint {stored}): data.folder or the data set changed"
        )
    try:
        return restore(trainer, state)
    except (KeyError, RuntimeError, ValueError, TypeError) as e:
        raise RunError(f"resume: checkpoint {run_dir / CHECKPOINT} is incomplete ({type(e).__name__}: {e})") from None


def _lock(run_dir: Path) -> FolderLock:
    """The run folder, made where it is new, locked for this process (a folder made here goes if that fails)."""
    created = not run_dir.exists()
    run_dir.mkdir(parents=True, exist_ok=True)
    lock = FolderLock(run_dir)
    try:
        lock.acquire()
    except RunFolderError as e:
        if created:
            remove_if_empty(run_dir, stop=run_dir.parent)
        raise RunError(str(e)) from None
    return lock


def _start_folder(cfg, trainer, progress: RunProgress, run_dir: Path, resolved: dict) -> list:
    """A new run's folder: an earlier run's files moved aside (overwrite=true), the config, iteration 0's
    checkpoint (a run killed at once resumes from it); no resumes yet."""
    if holds_run(run_dir):  # overwrite=true (checked above): nothing is deleted
        aside = move_aside(run_dir)
        append_log(run_dir, f"overwrite=true: the earlier run's files moved to {aside}")
    (run_dir / CONFIG).write_text(OmegaConf.to_yaml(OmegaConf.create(resolved)))
    save_state(trainer, progress, run_dir)
    append_log(run_dir, f"started {cfg.experiment} seed {cfg.seed}")
    return []


def _resume_folder(trainer, progress: RunProgress, run_dir: Path, resolved: dict, changes: dict) -> list:
    """A resumed run's folder: its logs cut back to the checkpoint, the changed config saved; its resumes."""
    step = progress.step
    dropped = truncate_logs(run_dir, step)
    resumes = list((read_status(run_dir) or {}).get("resumes", []))
    resumes.append({"at": progress.where(), "changed": changes})
    if changes:
        save_state(trainer, progress, run_dir)  # first the checkpoint with the new config, then the folder's config
        (run_dir / CONFIG).write_text(OmegaConf.to_yaml(OmegaConf.create(resolved)))
    shown = ", ".join(f"{k}: {old!r} -> {new!r}" for k, (old, new) in changes.items()) or "no changed keys"
    append_log(run_dir, f"resumed at {progress.where()} ({shown}; {dropped} metric rows after step {step} dropped)")
    return resumes


@dataclass
class Session:
    """Where a run trains and what it reports to: its folder, logger, whether it resumed, its resumes."""

    run_dir: Path
    logger: object
    resumed: bool
    resumes: list


def _run(cfg, trainer, progress: RunProgress, s: Session) -> dict:
    start = time.perf_counter()
    with stop_on_signals() as asked:
        try:
            summary = _train_and_evaluate(cfg, trainer, progress, s, asked)
        except BaseException as e:
            stopped = _stopped(e, asked, progress, s)
            if stopped is e:
                raise
            raise stopped from None
    summary["total_wall_s"] = round(time.perf_counter() - start, 2)
    write_json_atomic(s.run_dir / SUMMARY, summary)
    write_status(s.run_dir, "finished", where=progress.where(), resumes=s.resumes)
    append_log(s.run_dir, f"finished at {progress.where()}")
    return summary


def _train_and_evaluate(cfg, trainer, progress: RunProgress, s: Session, asked: list) -> dict:
    a = cfg.algorithm
    planned = (int(a.gan.pretrain_iterations) if trainer.needs_gan else 0) + int(a.actor_critic.max_iterations)
    summary = run_loop(
        trainer,
        progress,
        s.run_dir,
        logger=s.logger,
        stop_requested=lambda: bool(asked),
        show_progress=cfg.run.progress,
        on_log=Heartbeat(s.run_dir, s.resumes, planned, float(cfg.run.status_every_s)),
    )
    summary.update(
        run_dir=str(s.run_dir),
        device=str(trainer.device),
        resumed=s.resumed,
        resumes=s.resumes,
        data_fingerprint=trainer.data_fingerprint,
    )
    if asked:  # a signal during the last iteration: the run is trained, the evaluation not done
        raise TrainingInterrupted(progress.where())
    if cfg.eval.at_end:
        write_status(s.run_dir, "running", where="evaluation", resumes=s.resumes)
        metrics = evaluate_run(s.run_dir, (trainer, progress), inception=cfg.eval.inception)
        summary["eval"] = {k: metrics[k] for k in ("fidelity_iou", "fid_stroke") if k in metrics}
    return summary


def _stopped(e: BaseException, asked: list, progress: RunProgress, s: Session) -> BaseException:
    """What a run that stopped on ``e`` records in its folder, and the error it ends with (``e`` itself
    where it is none of the run's own)."""
    run_dir, where = s.run_dir, progress.where()
    if isinstance(e, TrainingInterrupted):
        signum = asked[0] if asked else signal.SIGINT
        name = signal.Signals(signum).name
        write_status(run_dir, "interrupted", where=str(e), reason=f"{name}", resumes=s.resumes)
        append_log(run_dir, f"interrupted by {name} at {e}; checkpoint saved")
        return RunInterrupted(
            f"{name}: the run stopped at {e} and saved its checkpoint; resume={run_dir} continues it", signum
        )
    if isinstance(e, KeyboardInterrupt):
        reason = "a second signal: stopped at once"
        write_status(run_dir, "interrupted", where=where, reason=reason, resumes=s.resumes)
        append_log(run_dir, f"interrupted at once at {where}; the checkpoint is {progress.saved_at}'s")
        return RunInterrupted(
            f"stopped at once at {where}; the last checkpoint is from {progress.saved_at}; "
            f"resume={run_dir} continues from it",
            signal.SIGINT,
        )
    if isinstance(e, NonFiniteLossError):
        write_status(run_dir, "failed", where=where, reason=str(e), resumes=s.resumes)
        append_log(run_dir, f"failed: {e}")
        return RunError(str(e).replace("resume=RUN", f"resume={run_dir}"))
    write_status(run_dir, "failed", where=where, reason=f"{type(e).__name__}: {e}", resumes=s.resumes)
    append_log(run_dir, f"failed: {type(e).__name__}: {e}")
    return e
