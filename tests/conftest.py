import logging
import os
import runpy
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest

if os.environ.get("PYTEST_XDIST_WORKER_COUNT"):
    # the suite runs on every core (pyproject: -n auto): each worker, and every process it starts, gets its
    # share of them. Set before numpy and torch load, since OpenMP and OpenBLAS size their pools once; an
    # OpenBLAS pool of every core in each worker spins for its share of the CPU (a 2,048-d sqrtm: 23 s of
    # CPU on one thread, 48 s on two)
    SHARE = str(max(1, (os.cpu_count() or 1) // int(os.environ["PYTEST_XDIST_WORKER_COUNT"])))
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[var] = SHARE

ROOT = Path(__file__).resolve().parents[1]
# the smallest run that is still a real run folder of train.py: tests that need a checkpoint, not skill
TINY = [
    "+experiment=smoke",
    "device=cpu",
    "run.progress=false",
    "eval.at_end=false",
    "logger=none",
    "run.images_every=0",
    "data.max_per_class=10",
    "algorithm.gan.pretrain_iterations=2",
    "algorithm.actor_critic.max_iterations=2",
    "algorithm.stop.min_iterations=1000",
]


@pytest.fixture(params=["cpu", "cuda"])
def device(request):
    import torch  # here, not above: the controller of an xdist run needs no torch (1.8 s before the workers start)

    if request.param == "cuda" and not torch.cuda.is_available():
        pytest.skip("no CUDA device")
    return request.param


def in_ci() -> bool:
    """Whether this is a CI run (.ci/run exports CI=1): there a test that needs a system tool fails
    where the tool is missing, instead of skipping, so a check never silently stops running."""
    return os.environ.get("CI", "").lower() not in ("", "0", "false", "no")


def skip_or_fail(reason: str):
    """Skip on a developer's machine; fail in CI (``in_ci``), where nothing may skip for a missing tool."""
    if in_ci():
        pytest.fail(f"{reason}: CI must have it (.ci/run installs it)")
    pytest.skip(reason)


@pytest.fixture(scope="session")
def chromium() -> str:
    """Debian's Chromium (``apt-get install chromium``), the browser of the report and page tests."""
    from calligraphy.report.browser import find_chromium

    path = find_chromium()
    if path is None:
        skip_or_fail("no chromium / chromium-browser / google-chrome on PATH (apt-get install chromium)")
    return path


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory):
    """One tiny trained run folder, shared by the tests that write with a run."""
    from hydra import compose, initialize_config_dir

    from calligraphy.run.training import train

    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        cfg = compose("config", overrides=TINY)
    folder = tmp_path_factory.mktemp("run")
    train(cfg, folder)
    return folder


@pytest.fixture(scope="session")
def report_run(tmp_path_factory):
    """The report's tiny smoke run of seed 0 (tests/test_report.py), trained once for the report's and the
    results' tests (one xdist_group, so one worker), which copy it into their sweeps."""
    import torch
    from test_report import tiny_run as train_report_run

    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # as the modules train theirs: tiny nets, a shared 2-core machine
    try:
        return train_report_run(tmp_path_factory.mktemp("report_run") / "run", 0)
    finally:
        torch.set_num_threads(threads)


@pytest.fixture
def script(monkeypatch, capsys):
    """``script("train.py", *args)``: a top-level script run in this process as ``python <script> args``
    runs it (``__main__``, sys.argv, its exit code, stdout and stderr), for the tests about what the script
    does. A new interpreter would import torch, TorchRL and Warp again (7.5 s of CPU); the tests about the
    process itself (signals, the lock, launchers, the modules loaded, peak memory) start real ones."""

    def run(name: str, *args: str, cwd: Path | None = None) -> SimpleNamespace:
        capsys.readouterr()  # what the test printed before is not the script's
        root = logging.getLogger()
        handlers, level = root.handlers[:], root.level  # Hydra's logging config adds a handler to the root
        code = 0
        with monkeypatch.context() as m:
            m.setattr(sys, "argv", [str(ROOT / name), *args])
            if cwd is not None:
                m.chdir(cwd)
            try:
                runpy.run_path(str(ROOT / name), run_name="__main__")
            except SystemExit as e:
                code = 0 if e.code is None else e.code if isinstance(e.code, int) else 1
                if isinstance(e.code, str):
                    print(e.code, file=sys.stderr)
            finally:
                root.handlers[:] = handlers
                root.setLevel(level)
        out, err = capsys.readouterr()
        return SimpleNamespace(returncode=code, stdout=out, stderr=err)

    return run
