"""status.json while a run trains (calligraphy/run/heartbeat.py), the runs listing (python -m calligraphy.runs), and
run folders from others opened without running their code."""

import json
import os
import shutil
import signal
import time
from datetime import datetime, timedelta
from pathlib import Path

import pytest
import torch
from hydra import compose, initialize_config_dir
from test_runfolder import train_py

import calligraphy.run.heartbeat as heartbeat
from calligraphy.core.checkpoint import CHECKPOINT, CheckpointError, load_checkpoint
from calligraphy.core.run_files import POLICY, RunFolderError
from calligraphy.core.run_status import FolderLock, read_status, write_status
from calligraphy.eval.__main__ import main as eval_main
from calligraphy.learners.progress import RunProgress
from calligraphy.nets.policy import load_run_policy
from calligraphy.run.heartbeat import Heartbeat
from calligraphy.run.training import train
from calligraphy.runs import describe_run, list_runs
from calligraphy.runs.__main__ import main as runs_main

ROOT = Path(__file__).resolve().parents[1]


class Clock:
    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


def test_the_heartbeat_rewrites_status_when_due_with_where_progress_and_time_left(tmp_path):
    clock, progress = Clock(), RunProgress()
    beat = Heartbeat(tmp_path, [], planned_steps=100, every_s=5.0, clock=clock)
    beat(progress, {"train/loss_generator": 1.5})  # the first log point: written at once
    first = read_status(tmp_path)
    assert first["state"] == "running" and first["step"] == 0 and first["left_s_at_most"] is None
    for _ in range(4):
        progress.gan_done()
        clock.t += 1.0
        beat(progress, {"train/loss_generator": 1.5})
        assert read_status(tmp_path)["step"] == 0  # not due: at most every 5 s
    progress.gan_done()
    clock.t += 1.0
    beat(progress, {"train/loss_generator": 0.25, "time/iteration_ms": 3.0})
    now = read_status(tmp_path)
    assert now["step"] == 5 and now["where"] == "gan iteration 5" and now["planned_steps"] == 100
    assert now["elapsed_s"] == 5.0 and now["left_s_at_most"] == 95.0  # 95 steps at 1 s a step
    assert now["metrics"] == {"loss_generator": 0.25}


def test_the_listing_tells_a_running_run_from_one_that_died(tmp_path, capsys):
    running, died, finished = tmp_path / "a", tmp_path / "b", tmp_path / "c" / "d"
    for folder, state in ((running, "running"), (died, "running"), (finished, "finished")):
        folder.mkdir(parents=True)
        (folder / "config.yaml").write_text("seed: 0\n")
        write_status(folder, state, where="actor-critic iteration 30", step=40, planned_steps=80)
    lock = FolderLock(running).acquire()  # a process trains in it (this one); nobody holds died's lock
    try:
        rows = {Path(r["folder"]).name: r for r in list_runs([tmp_path])}
        assert {k: r["state"] for k, r in rows.items()} == {"a": "running", "b": "died", "d": "finished"}
        assert rows["a"]["progress"] == 0.5 and rows["a"]["age_s"] < 60
        later = describe_run(finished, now=datetime.now() + timedelta(hours=2))
        assert 7100 < later["age_s"] < 7300
        assert runs_main([str(tmp_path)]) == 0
        out = capsys.readouterr().out.splitlines()
        assert len(out) == 3 and out[1].startswith("died") and "50%" in out[1]
        assert runs_main([str(tmp_path), "--json"]) == 0
        assert len(json.loads(capsys.readouterr().out)) == 3
    finally:
        lock.release()
    assert runs_main([str(tmp_path / "nowhere")]) == 1
    assert capsys.readouterr().err.startswith("error: ")


def test_a_training_run_beats_at_its_log_points(tmp_path, monkeypatch):
    """train() writes status.json at the run's log points while it trains, each beat further on."""
    beats = []
    real = heartbeat.write_status

    def record(folder, state, **info):
        beats.append((state, info["step"], info["where"]))
        real(folder, state, **info)

    monkeypatch.setattr(heartbeat, "write_status", record)
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        cfg = compose(
            "config",
            overrides=["+experiment=smoke", "device=cpu", "run.progress=false", "eval.at_end=false", "logger=none"]
            + [
                "run.status_every_s=0",
                "algorithm.gan.pretrain_iterations=10",
                "algorithm.actor_critic.max_iterations=10",
            ],
        )
    train(cfg, tmp_path / "run")
    steps = [s for _, s, _ in beats]
    assert len(beats) >= 4 and steps == sorted(steps) and len(set(steps)) == len(steps)
    assert {state for state, _, _ in beats} == {"running"} and beats[-1][2].startswith("actor-critic")
    assert read_status(tmp_path / "run")["state"] == "finished"


class RunsCode:
    """A pickle that would run ``touch`` when unpickled: what a run folder from a stranger may hold."""

    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


def test_a_checkpoint_that_would_run_code_is_refused_unread(tiny_run, tmp_path, capsys):
    shared = tmp_path / "shared_run"
    shutil.copytree(tiny_run, shared, ignore=shutil.ignore_patterns(".lock"))
    marker = tmp_path / "PWNED"
    state = torch.load(shared / CHECKPOINT, weights_only=True)
    torch.save({**state, "models": {**state["models"], "extra": RunsCode(marker)}}, shared / CHECKPOINT)
    (shared / POLICY).unlink()  # the policy is read through the checkpoint
    with pytest.raises(CheckpointError, match="holds more than tensors and plain values, refused unread"):
        load_checkpoint(shared / CHECKPOINT)
    assert eval_main([str(shared), "--json"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "refused unread" in err and "posix.system" in err
    with pytest.raises(RunFolderError, match="refused unread"):
        load_run_policy(shared)
    assert not marker.exists()


# the heartbeat at a tenth of its default interval (run.status_every_s: 5), so that the watch sees as many
# beats in seconds as the default gives in a minute, with a log point at every iteration (run.log_every: 1) so
# that a beat is due at most an iteration late; the gap allowed is 4 intervals, for a loaded CPU
BEAT_EVERY_S = 0.5
BEAT_GAP_S = 2.0  # the longest status.json may go unchanged while a run trains
WARM_UP_S = 10.0  # from the run's first status to its first step on (data, nets, Warp's kernels loaded)
WATCH_S = 6.0  # how long the training process is watched from then: twelve beats


def test_a_training_process_beats_every_few_seconds_and_is_listed_died_after_sigkill(tmp_path, capsys):
    """train.py in its own process: status.json's step moves on at least every BEAT_GAP_S while it
    trains; SIGKILLed, python -m calligraphy.runs lists it as died."""
    run = tmp_path / "run"
    args = ["+experiment=smoke", "run.progress=false", "logger=none", "run.checkpoint_every=0", "run.images_every=0"]
    args += [f"run.status_every_s={BEAT_EVERY_S}", "run.log_every=1"]
    first = train_py(*args, "algorithm.gan.pretrain_iterations=100000000", f"hydra.run.dir={run}")
    try:
        deadline = time.time() + 120
        while (read_status(run) or {}).get("state") != "running":
            assert first.poll() is None and time.time() < deadline, first.stderr.read() if first.poll() else "timeout"
            time.sleep(0.2)
        last, running = read_status(run).get("step"), time.monotonic()
        while (read_status(run) or {}).get("step", last) == last:  # the first beat that moves on
            assert first.poll() is None and time.monotonic() - running < WARM_UP_S, "no step within the warm-up"
            time.sleep(0.05)
        changes, last, start = [], read_status(run).get("step"), time.monotonic()
        while time.monotonic() - start < WATCH_S:
            step = (read_status(run) or {}).get("step", last)
            if step != last:
                changes.append(time.monotonic())
                last = step
            time.sleep(0.2)
        gaps = [b - a for a, b in zip([start, *changes], [*changes, time.monotonic()])]
        assert len(changes) >= WATCH_S / BEAT_GAP_S and max(gaps) < BEAT_GAP_S, gaps
        assert read_status(run)["where"].startswith("gan iteration") and runs_main([str(tmp_path)]) == 0
        assert capsys.readouterr().out.startswith("running")
        first.send_signal(signal.SIGKILL)
        first.communicate(timeout=60)
    finally:
        if first.poll() is None:
            first.kill()
            first.communicate()
    assert runs_main([str(tmp_path)]) == 0
    (line,) = capsys.readouterr().out.splitlines()
    assert line.startswith("died") and "gan iteration" in line and str(run) in line
