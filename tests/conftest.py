import os
from pathlib import Path

import pytest
import torch

if os.environ.get("PYTEST_XDIST_WORKER_COUNT"):
    # the suite runs on every core (pyproject: -n auto); one worker's torch should not take them all too
    torch.set_num_threads(max(1, (os.cpu_count() or 1) // int(os.environ["PYTEST_XDIST_WORKER_COUNT"])))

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

DEVICES = [
    "cpu",
    pytest.param("cuda", marks=pytest.mark.skipif(not torch.cuda.is_available(), reason="no CUDA device")),
]


@pytest.fixture(params=DEVICES)
def device(request):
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
