"""Run folders (calligraphy/run/folder.py) and bad input at every entry point: issue cases 1-10, the
chaos test (SIGKILL at random points, resumed each time) and two train.py processes on one folder.

In-process calls (train(), the CLIs' main(argv) with capsys) where they are faithful; real processes
only for what needs one: signals, the lock, Hydra's folder creation, SIGKILL."""

import json
import multiprocessing
import os
import random
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from calligraphy.core.checkpoint import CHECKPOINT
from calligraphy.core.run_status import read_status, state_of
from calligraphy.learners.progress import NAN_HINT
from calligraphy.run.training import RunError, RunInterrupted, train

ROOT = Path(__file__).resolve().parents[1]
BASE = ["+experiment=smoke", "device=cpu", "run.progress=false", "run.images_every=0"]
ATOMIC = (CHECKPOINT, "eval.json", "summary.json", "written.pt", "status.json")


def config(*overrides):
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        return compose("config", overrides=[*BASE, *overrides])


def snapshot(folder: Path) -> dict:
    return {
        str(p.relative_to(folder)): (p.stat().st_mtime_ns, p.stat().st_size, p.stat().st_mode)
        for p in sorted(folder.rglob("*"))
    }


def csv_rows(folder: Path) -> dict:
    """Each CSV's rows; of the timings (time/), their steps only."""
    rows = {str(p.relative_to(folder)): p.read_text().splitlines() for p in sorted((folder / "logs").rglob("*.csv"))}
    return {k: [r.split(",")[0] for r in v] if "/time/" in k else v for k, v in rows.items()}


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """A finished, evaluated smoke run (CSV logs): copied by the tests that change it."""
    folder = tmp_path_factory.mktemp("finished") / "run"
    train(config(), folder)
    return folder


def copy_of(folder: Path, tmp_path: Path) -> Path:
    dest = tmp_path / "copy"
    shutil.copytree(folder, dest)
    return dest


# ---- case 1: results overwritten or mixed ----------------------------------------------------------
def test_training_into_a_run_is_refused_and_overwrite_moves_it_aside(finished, tmp_path):
    run = copy_of(finished, tmp_path)
    before = snapshot(run)
    with pytest.raises(RunError, match=r"already holds a run \(finished\).*resume=.*overwrite=true"):
        train(config("seed=2", "eval.at_end=false"), run)
    assert snapshot(run) == before
    old = {n: (run / n).read_bytes() for n in (CHECKPOINT, "eval.json", "written.pt", "config.yaml")}
    rows = csv_rows(run)
    train(config("seed=2", "eval.at_end=false", "overwrite=true"), run)
    (aside,) = (run / "previous").iterdir()
    assert re.fullmatch(r"\d{4}-\d\d-\d\d_\d\d-\d\d-\d\d(_\d+)?", aside.name)
    assert {n: (aside / n).read_bytes() for n in old} == old  # moved, not deleted
    assert csv_rows(aside) == rows
    assert (
        not (run / "eval.json").exists() and not (run / "written.pt").exists()
    )  # nothing of the old model beside the new
    assert OmegaConf.load(run / "config.yaml").seed == 2
    assert csv_rows(run).keys() == rows.keys() and all(len(csv_rows(run)[k]) == len(v) for k, v in rows.items())
    assert state_of(run) == "finished" and "overwrite=true" in (run / "run.log").read_text()
    from calligraphy.report import ReportError, find_runs

    with pytest.raises(ReportError, match="no run folders"):  # the moved-aside run is not reported as this one
        find_runs([run])


# ---- cases 2, 3, 4: resume -------------------------------------------------------------------------
def test_resume_refuses_empty_checks_the_checkpoint_and_applies_overrides(finished, tmp_path):
    with pytest.raises(RunError, match="resume= is empty"):
        train(config("resume="), tmp_path / "new")
    assert not (tmp_path / "new").exists()

    run = copy_of(finished, tmp_path)
    before = snapshot(run)
    with pytest.raises(RunError, match="config group 'learner'"):
        train(
            config(f"resume={run}"), tmp_path / "x", overrides=[f"resume={run}", "+experiment=smoke", "learner=stable"]
        )
    with pytest.raises(RunError, match="config group 'experiment'"):
        train(config(f"resume={run}"), tmp_path / "x", overrides=[f"resume={run}", "+experiment=paper"])
    # case 4: a checkpoint of another run with the same network shapes
    other = tmp_path / "other"
    train(config("algorithm.exploration.type=none", "eval.at_end=false", "logger=none"), other)
    shutil.copy(run / CHECKPOINT, tmp_path / "mine.pt")
    shutil.copy(other / CHECKPOINT, run / CHECKPOINT)
    with pytest.raises(RunError, match=r"not this folder's run.*algorithm\.exploration\.type"):
        train(config(f"resume={run}"), tmp_path / "x", overrides=[])
    shutil.copy(tmp_path / "mine.pt", run / CHECKPOINT)
    state = torch.load(run / CHECKPOINT, weights_only=False)
    state["data_fingerprint"] = "0" * 16
    torch.save(state, tmp_path / "other_data.pt")
    shutil.copy(tmp_path / "other_data.pt", run / CHECKPOINT)
    with pytest.raises(RunError, match="training data differ"):
        train(config(f"resume={run}"), tmp_path / "x", overrides=[])
    shutil.copy(tmp_path / "mine.pt", run / CHECKPOINT)
    os.utime(run / CHECKPOINT, ns=before[CHECKPOINT][:1] * 2)
    assert snapshot(run) == before and not (tmp_path / "x").exists()

    # case 3: the overrides given with resume= are applied and recorded
    summary = train(
        config(f"resume={run}"),
        tmp_path / "x",
        overrides=[f"resume={run}", "eval.at_end=false", "algorithm.lr=0.0005", "device=cpu"],
    )
    assert (run / "eval.json").stat().st_mtime_ns == before["eval.json"][0]  # eval.at_end=false: not re-evaluated
    assert summary["resumes"][-1]["changed"] == {"eval.at_end": [True, False], "algorithm.lr": [0.001, 0.0005]}
    assert json.loads((run / "summary.json").read_text())["resumes"][-1]["changed"]["algorithm.lr"] == [0.001, 0.0005]
    assert "algorithm.lr: 0.001 -> 0.0005" in (run / "run.log").read_text()
    assert OmegaConf.load(run / "config.yaml").algorithm.lr == 0.0005
    assert torch.load(run / CHECKPOINT, weights_only=False)["config"]["algorithm"]["lr"] == 0.0005


# ---- case 5: the NaN guard ---------------------------------------------------------------------------
def test_nan_guard_catches_bad_actions_keeps_the_last_good_state_and_names_real_keys(tmp_path):
    run = tmp_path / "run"
    with pytest.raises(RunError, match="non-finite|loss became") as err:
        train(config("algorithm.actor_lr=1e30", "eval.at_end=false", "logger=none"), run)
    assert f"resume={run}" in str(err.value) and "gan.lipschitz" not in str(err.value)
    cfg = config()
    for key in re.findall(r"algorithm\.\w+", NAN_HINT):
        assert key.split(".")[1] in cfg.algorithm, key  # a key of conf/algorithm/paper.yaml
    status = read_status(run)
    assert status["state"] == "failed" and "actions" in status["reason"] or "loss" in status["reason"]
    state = torch.load(run / CHECKPOINT, weights_only=False)
    assert all(torch.isfinite(v).all() for net in state["models"].values() for v in net.values())
    # the last good state is from before the bad step: resuming with the hint's advice trains on
    summary = train(config(f"resume={run}"), tmp_path / "x", overrides=[f"resume={run}", "algorithm.actor_lr=0.0001"])
    assert summary["ac_iterations"] > 0 and state_of(run) == "finished"


# ---- cases 6 and 7: an interrupted run, stated as such, resumed without duplicated rows ---------------
def test_sigint_checkpoints_and_an_unfinished_run_is_stated_everywhere(finished, tmp_path, monkeypatch, capsys):
    import calligraphy.run.loop as loop
    from calligraphy.eval.__main__ import main as eval_main
    from calligraphy.report import ReportError, build_report

    original = loop.after_iteration

    def ctrl_c(run, it, bar, last):
        out = original(run, it, bar, last)
        if run.progress.phase == "actor_critic" and it == 13:
            os.kill(os.getpid(), signal.SIGINT)  # the real signal, through the run's handler
        return out

    monkeypatch.setattr(loop, "after_iteration", ctrl_c)
    run = tmp_path / "run"
    with pytest.raises(RunInterrupted, match="SIGINT: the run stopped at actor-critic iteration 13"):
        train(config(), run)  # the config of `finished`, the same run uninterrupted
    monkeypatch.undo()
    assert read_status(run)["state"] == "interrupted"
    assert torch.load(run / CHECKPOINT, weights_only=False)["ac_iteration"] == 13  # saved at the boundary
    # case 7: evaluating, reporting and writing with it say it is not finished
    assert eval_main([str(run), "--json"]) == 0
    err = capsys.readouterr().err
    assert "not finished: interrupted at actor-critic iteration 13" in err
    assert json.loads((run / "eval.json").read_text())["trained"]["phase"] == "actor_critic"
    with pytest.raises(ReportError, match=r"no finished runs.*interrupted"):
        build_report([run], tmp_path / "report")
    paths = build_report([run, finished], tmp_path / "report")
    assert paths["runs"] == [finished] and paths["unfinished"] == [(run, "interrupted")]
    from calligraphy.writing.stroke import write_stroke

    stroke = np.full((64, 64), 255, np.uint8)
    cv2.line(stroke, (10, 34), (54, 30), 0, 6)
    cv2.imwrite(str(tmp_path / "stroke.png"), stroke)
    written = write_stroke(run, tmp_path / "stroke.png", stroke="j", out_dir=tmp_path / "out")
    assert "not finished: interrupted" in written["warning"]
    assert json.loads((tmp_path / "out" / "waypoints.json").read_text())["run"]["state"] == "interrupted"
    # case 6: resumed, it logs each step once, the same rows as the uninterrupted run, and evaluates as it
    train(config(f"resume={run}"), tmp_path / "x", overrides=[])
    assert csv_rows(run) == csv_rows(finished)
    ev = [json.loads((f / "eval.json").read_text()) for f in (run, finished)]
    assert state_of(run) == "finished" and ev[0]["trained"]["phase"] == "done"
    assert {k: v for k, v in ev[0].items() if k != "run_dir"} == {k: v for k, v in ev[1].items() if k != "run_dir"}


# ---- case 8: bad input at every entry point, one line, nothing written --------------------------------
def test_bad_input_is_one_error_line_and_writes_nothing(finished, tmp_path, capsys):
    from calligraphy.eval.__main__ import main as eval_main

    def eval_error(path, match):
        assert eval_main([str(path), "--json"]) == 1
        err = capsys.readouterr().err
        assert err.startswith("error: ") and err.count("\n") == 1 and re.search(match, err), err

    eval_error(tmp_path / "nonexistent", "does not exist")
    (tmp_path / "empty").mkdir()
    eval_error(tmp_path / "empty", "holds no config.yaml")
    run = copy_of(finished, tmp_path)
    (run / "written.pt").unlink()
    shutil.move(run / CHECKPOINT, tmp_path / "ck.pt")
    eval_error(run, "holds no checkpoint.pt")
    (run / CHECKPOINT).write_bytes(b"garbage")
    eval_error(run, "corrupt")
    shutil.move(tmp_path / "ck.pt", run / CHECKPOINT)
    before = snapshot(run)
    # train: bad values refused before any folder is made
    (tmp_path / "no_images").mkdir()
    for override, match in [
        ("seed=abc", "seed must be an integer"),
        ("algorithm.batch_size=0", "batch_size must be between 1"),
        ("algorithm.batch_size=-1", "batch_size must be between 1"),
        ("device=tpu", "device='tpu'"),
        (f"data.folder={tmp_path / 'no_images'}", "no class sub-folders"),
    ]:
        with pytest.raises(RunError, match=match):
            train(config(override), tmp_path / "new")
        assert not (tmp_path / "new").exists(), override
    # resume: a corrupt config.yaml, a checkpoint missing a key
    good = (run / "config.yaml").read_text()
    (run / "config.yaml").write_text("model: [unclosed\n")
    with pytest.raises(RunError, match="config.yaml is corrupt"):
        train(config(f"resume={run}"), tmp_path / "new", overrides=[])
    (run / "config.yaml").write_text(good.replace("model:", "modelx:", 1))
    with pytest.raises(RunError, match="lacks the key model"):
        train(config(f"resume={run}"), tmp_path / "new", overrides=[])
    (run / "config.yaml").write_text(good)
    state = torch.load(run / CHECKPOINT, weights_only=False)
    shutil.move(run / CHECKPOINT, tmp_path / "ck.pt")
    del state["optimizers"]
    torch.save(state, run / CHECKPOINT)
    with pytest.raises(RunError, match="incomplete"):
        train(config(f"resume={run}"), tmp_path / "new", overrides=[])
    shutil.move(tmp_path / "ck.pt", run / CHECKPOINT)
    for name in ("config.yaml", CHECKPOINT):
        os.utime(run / name, ns=(before[name][0], before[name][0]))
    assert snapshot(run) == before and not (tmp_path / "new").exists()


def test_bad_input_to_the_env_and_the_data_cli_is_one_error_line(capsys):
    # the env: no action, rand_step, batch_size=0, CUDA without CUDA
    from calligraphy.data import StrokeDataset
    from calligraphy.data.__main__ import main as data_main
    from envs import CalligraphyEnv

    source = StrokeDataset(split="train", max_per_class=10).as_source()
    env = CalligraphyEnv(batch_size=2, source=source)
    with pytest.raises(ValueError, match="step needs 'action'"):
        env.step(env.reset())
    assert env.rand_step()["next", "written"].shape == (2, 1, 32, 32)
    with pytest.raises(ValueError, match="batch_size must be an integer >= 1"):
        CalligraphyEnv(batch_size=0, source=source)
    if not torch.cuda.is_available():
        with pytest.raises(ValueError, match="sees no CUDA device"):
            CalligraphyEnv(batch_size=2, device="cuda", source=source)
    # the data CLI: an empty class list is an error, not the defaults
    assert data_main(["stats", "--classes", ""]) == 2
    assert capsys.readouterr().err.startswith("error: no stroke classes given")


# ---- case 9: inputs that make no stroke, allocations without bound, impossible geometry -------------
def test_no_stroke_and_unbounded_inputs_are_refused_with_their_limits(finished, tmp_path):
    from calligraphy.data import load_image_folder
    from calligraphy.writing.errors import WriteError
    from calligraphy.writing.limits import DEFAULT_LIMITS
    from calligraphy.writing.stroke import write_stroke
    from envs import BoardFrame
    from envs.arm import ArmGeometry

    dust = np.full((4000, 4000), 255, np.uint8)
    dust[2000, 2000] = 0
    cv2.imwrite(str(tmp_path / "dust.png"), dust)
    with pytest.raises(WriteError, match=r"1 ink pixels.*minimum of 8000"):
        write_stroke(finished, tmp_path / "dust.png", stroke="j", out_dir=tmp_path / "out")
    cv2.imwrite(str(tmp_path / "tiny.png"), np.array([[0, 255]], np.uint8))
    with pytest.raises(WriteError, match="2x1 px: too small.*>= 16 px"):
        write_stroke(finished, tmp_path / "tiny.png", stroke="j", out_dir=tmp_path / "out")
    stroke = np.full((200, 200), 255, np.uint8)
    cv2.line(stroke, (40, 110), (165, 92), 0, 16)
    cv2.imwrite(str(tmp_path / "stroke.png"), stroke)
    with pytest.raises(
        WriteError, match=f"more than the {DEFAULT_LIMITS.max_samples:,} left of .*limits.max_samples: raise speed_m_s"
    ):
        write_stroke(finished, tmp_path / "stroke.png", stroke="j", out_dir=tmp_path / "out", speed_m_s=1e-9)
    assert not (tmp_path / "out").exists()
    with pytest.raises(ValueError, match="side must be > 0"):
        BoardFrame(side=-0.06)
    with pytest.raises(ValueError, match="j2_limits must be .*low < high"):
        ArmGeometry(j2_limits=(90.0, -10.0))
    # a stray readme beside the scans is skipped, not fatal
    (tmp_path / "scans" / "j").mkdir(parents=True)
    cv2.imwrite(str(tmp_path / "scans" / "j" / "a.png"), stroke)
    (tmp_path / "scans" / "j" / "readme.txt").write_text("scanned 2026")
    ds = load_image_folder(tmp_path / "scans")
    assert len(ds) == 1 and [p.name for p in ds.skipped] == ["readme.txt"]


# ---- case 10: atomically written files get the folder's mode -----------------------------------------
def test_atomic_files_get_the_umask_mode(finished):
    umask = os.umask(0)
    os.umask(umask)
    for name in ATOMIC:
        assert (
            (finished / name).stat().st_mode & 0o777
            == 0o666 & ~umask
            == (finished / "config.yaml").stat().st_mode & 0o777
        ), name


# ---- real processes: Hydra's folder, the lock, SIGTERM --------------------------------------------------
def train_py(*args, cwd=ROOT):
    env = {**os.environ, "PYTHONPATH": str(ROOT), "OMP_NUM_THREADS": "1"}
    return subprocess.Popen(
        [sys.executable, str(ROOT / "train.py"), *args],
        cwd=cwd,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def test_two_train_py_into_one_folder_sigterm_and_a_refused_start(tmp_path):
    run, elsewhere = tmp_path / "run", tmp_path / "elsewhere"
    elsewhere.mkdir()
    # GAN pre-training without end, no logger, no periodic checkpoint: after its start it writes nothing
    long = [
        "+experiment=smoke",
        "run.progress=false",
        "logger=none",
        "run.checkpoint_every=0",
        "run.images_every=0",
        "algorithm.gan.pretrain_iterations=100000000",
        f"hydra.run.dir={run}",
    ]
    first = train_py(*long)
    try:
        refused = train_py(
            "+experiment=smoke", "seed=abc", cwd=elsewhere
        )  # Hydra's default runs/smoke/seed-abc/<time>/
        out, err = refused.communicate(timeout=120)
        assert refused.returncode == 1 and err.strip().splitlines() == ["error: seed must be an integer, got 'abc'"], (
            err
        )
        assert list(elsewhere.iterdir()) == []  # Hydra made runs/... before main(); the refused start removed it
        deadline = time.time() + 120
        while (read_status(run) or {}).get("state") != "running":
            assert first.poll() is None and time.time() < deadline, (
                first.stderr.read() if first.poll() is not None else "timeout"
            )
            time.sleep(0.2)
        before = snapshot(run)
        before.pop("status.json")  # the first run's heartbeat rewrites it while it trains
        second = train_py(*long)
        out, err = second.communicate(timeout=120)
        assert second.returncode == 1 and f"process {first.pid} is training in it" in err and "Traceback" not in err, (
            err
        )
        after = snapshot(run)
        after.pop("status.json")
        assert after == before and first.poll() is None  # nothing of the first changed; it trains on
        status = read_status(run)
        assert status["state"] == "running" and status["pid"] == first.pid  # the second wrote no status of its own
        first.send_signal(signal.SIGTERM)
        out, err = first.communicate(timeout=120)
        assert first.returncode == 128 + signal.SIGTERM and "Traceback" not in err, err
        assert "interrupted: SIGTERM: the run stopped at" in err
        status = read_status(run)
        assert status["state"] == "interrupted" and status["reason"] == "SIGTERM"
    finally:
        if first.poll() is None:  # a failed assertion above must not leave it training
            first.kill()
            first.communicate()
    assert torch.load(run / CHECKPOINT, weights_only=False)["gan_iteration"] > 0  # saved at the boundary


# ---- the chaos test: SIGKILL at random points, resumed each time --------------------------------------
# servo noise on: the env's noise generator must come back with the checkpoint for the runs to agree
CHAOS = [
    "algorithm.stop.min_iterations=1000",
    "run.checkpoint_every=20",
    "eval.samples_per_class=10",
    "robot.servo.noise_deg=0.5",
]


def _attempt(run_dir: str, resume: bool, phase: str, at: int) -> None:
    """In a fresh process: train (or resume) the chaos run and SIGKILL itself at (phase, iteration)."""
    import calligraphy.run.evaluation as evaluation
    import calligraphy.run.loop as loop

    original = loop.after_iteration

    def dying(run, it, bar, last):
        out = original(run, it, bar, last)
        if run.progress.phase == phase and it == at:
            os.kill(os.getpid(), signal.SIGKILL)
        return out

    loop.after_iteration = dying
    if phase == "evaluation":
        evaluation.fidelity = lambda *a, **k: os.kill(os.getpid(), signal.SIGKILL)
    cfg = config(*CHAOS, *([f"resume={run_dir}"] if resume else []))
    train(cfg, Path(run_dir), overrides=[])


def test_chaos_sigkill_and_resume_ends_as_an_uninterrupted_run(tmp_path, monkeypatch):
    monkeypatch.setenv("OMP_NUM_THREADS", "1")
    # children start with everything imported: forked from here when torch runs one thread (no OpenMP
    # pool to inherit), else from a fresh fork server
    ctx = multiprocessing.get_context("fork" if torch.get_num_threads() == 1 else "forkserver")
    if ctx.get_start_method() == "forkserver":
        ctx.set_forkserver_preload(["calligraphy.run.training", "calligraphy.run.evaluation", "hydra", "torchrl"])
    rng = random.Random(int(os.environ.get("CHAOS_SEED", "13")))
    kills = [("gan", k) for k in sorted(rng.sample(range(1, 10), 2))]
    kills += [("actor_critic", k) for k in sorted(rng.sample(range(1, 30), 2))] + [("evaluation", 0)]
    run = tmp_path / "chaos"
    for i, (phase, at) in enumerate(kills):
        p = ctx.Process(target=_attempt, args=(str(run), i > 0, phase, at))
        p.start()
        p.join(120)
        assert p.exitcode == -signal.SIGKILL, (phase, at, p.exitcode)
        assert state_of(run) == "died"
    # the children trained on one thread; so must the rest here, or CPU reductions (convolutions) split
    # across threads round differently and the parameters differ in their last bits
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        train(config(*CHAOS, f"resume={run}"), tmp_path / "x", overrides=[])
        whole = tmp_path / "whole"
        train(config(*CHAOS), whole)
    finally:
        torch.set_num_threads(threads)
    a, b = (torch.load(f / CHECKPOINT, weights_only=False) for f in (run, whole))
    for name in a["models"]:
        for key, value in a["models"][name].items():
            assert torch.equal(value, b["models"][name][key]), (name, key)
    untimed = [[{k: v for k, v in h.items() if not k.startswith("time/")} for h in c["history"]] for c in (a, b)]
    assert a["counts"] == b["counts"] and untimed[0] == untimed[1]
    ev = [json.loads((f / "eval.json").read_text()) for f in (run, whole)]
    assert {k: v for k, v in ev[0].items() if k != "run_dir"} == {k: v for k, v in ev[1].items() if k != "run_dir"}
    rows = csv_rows(run)
    assert rows == csv_rows(whole)
    for lines in rows.values():
        steps = [line.split(",")[0] for line in lines]
        assert len(steps) == len(set(steps))  # no metric row twice
    assert len(read_status(run)["resumes"]) == len(kills)
