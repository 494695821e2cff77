"""Sweeps (sweeps/sweep/*.yaml) and launchers: what each sweep expands to, and real multiruns under
joblib, submitit_local and the basic launcher (every experiment at the smoke budget)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from hydra import compose, initialize_config_dir
from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
from hydra.core.override_parser.overrides_parser import OverridesParser

from calligraphy.core.checkpoint import CHECKPOINT

ROOT = Path(__file__).resolve().parents[1]
# the cheapest runs: no evaluation, no images, no logger, no progress bar, the CPU
FAST = ["run.progress=false", "eval.at_end=false", "run.images_every=0", "logger=none", "device=cpu"]
# the smoke budget cut to a few iterations of each phase, for the tests of the sweeps' machinery (launchers,
# every experiment): test_training.py runs a whole smoke run
FEW = [
    "algorithm.gan.pretrain_iterations=3",
    "algorithm.actor_critic.max_iterations=6",
    "algorithm.actor_critic.discriminator_every=3",
    "algorithm.stop.min_iterations=4",
]
# every experiment the project ships; a missing or an unlisted conf/experiment/*.yaml fails the glob test
EXPERIMENTS = {
    "paper",
    "subaction_sac_fidelity",
    "subaction_td3_fidelity",
    "subaction_sac_gan",
    "subaction_td3_gan",
    "smoke",
    "ablation_nonoise",
    "ablation_cosine_ddpg",
    "baseline_chao_gan",
    "conditional_reward",
    "pathwise",
    "pathwise_pair",
    "pathwise_fidelity",
    "pathwise_fidelity_mixed",
    "pathwise_fidelity_adversarial",
    "best",
    "supervised",
}
SWEEPS = {
    "table2": ({"paper", "ablation_nonoise", "ablation_cosine_ddpg"}, {0, 1, 2}),
    "table3": ({"paper", "baseline_chao_gan"}, {0, 1, 2}),
    "fidelity": (
        {"paper", "ablation_nonoise", "ablation_cosine_ddpg", "baseline_chao_gan", "conditional_reward"},
        {0, 1, 2},
    ),
    "smoke": ({"smoke"}, {0, 1}),
    "learning": ({"paper", "conditional_reward"}, {0, 1, 2}),
    "learning_cosine": ({"ablation_cosine_ddpg"}, {0, 1, 2}),
    "learning_class_aware": ({"paper"}, {0, 1, 2}),
}
RECIPES = {
    "learning": "stable_adversarial",
    "learning_cosine": "stable",
    "learning_class_aware": "class_aware",
}  # conf/learner/ of each sweep


def multirun(*args, timeout=240):
    # one torch thread per run: on a shared 2-core machine, parallel runs with a thread pool each
    # oversubscribe it (a smoke run goes from ~2 s to ~30 s)
    path = os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH", "")) if p)
    env = {**os.environ, "PYTHONPATH": path, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    res = subprocess.run(
        [sys.executable, "train.py", *args, *FAST], cwd=ROOT, env=env, capture_output=True, text=True, timeout=timeout
    )
    assert res.returncode == 0, res.stderr[-3000:]
    return res


def run_folders(sweep_dir):
    """The job folders of a multirun: {job number: folder}, each checked to hold a finished run."""
    folders = {}
    for d in sorted(Path(sweep_dir).iterdir()):
        if not d.is_dir() or d.name.startswith("."):
            continue
        for name in ("config.yaml", CHECKPOINT, "summary.json"):
            assert (d / name).is_file(), f"{d.name} has no {name}"
        summary = json.loads((d / "summary.json").read_text())
        assert Path(summary["run_dir"]).resolve() == d.resolve()  # the run wrote where Hydra put its job
        assert summary["ac_iterations"] > 0
        folders[int(d.name.split("_", 1)[0])] = d
    return folders


def experiment_and_seed(folder):
    cfg = yaml.safe_load((folder / "config.yaml").read_text())
    return cfg["experiment"], cfg["seed"]


def expand(sweep):
    """The jobs a sweep launches, each as its overrides, the way Hydra's BasicSweeper makes them
    (its params, then the command line, through split_arguments), and each job's composed config."""
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        cfg = compose("config", overrides=[f"+sweep={sweep}"], return_hydra_config=True)
        assert cfg.hydra.mode.name == "MULTIRUN"  # a sweep without -m still sweeps
        assert cfg.hydra.sweeper._target_.endswith("BasicSweeper")
        params = [f"{k}={v}" for k, v in cfg.hydra.sweeper.params.items()] + [f"+sweep={sweep}"]
        (batch,) = BasicSweeper.split_arguments(OverridesParser.create().parse_overrides(params), max_batch_size=None)
        jobs = [compose("config", overrides=job) for job in batch]
    return batch, jobs


@pytest.mark.parametrize("sweep", sorted(SWEEPS))
def test_sweep_expands_to_its_jobs(sweep):
    experiments, seeds = SWEEPS[sweep]
    batch, jobs = expand(sweep)
    assert len(batch) == len(experiments) * len(seeds)  # table2: 9, table3: 6, fidelity: 15, smoke: 2
    got = [(job.experiment, job.seed) for job in jobs]
    assert sorted(got) == sorted((e, s) for e in experiments for s in seeds)
    for job in jobs:  # each job composes its experiment's file (an unknown name fails in compose)
        assert job.experiment in EXPERIMENTS
        assert job.recipe == RECIPES.get(sweep, "paper")


def test_every_learner_runs_with_every_reward(tmp_path):
    """The learner settings (conf/learner/) compose with each reward, and each reward and each learner
    trains, a few iterations of each phase (three runs cover them: a run costs seconds, a composition nothing)."""
    rewards, learners = ("smoke", "ablation_cosine_ddpg", "conditional_reward"), ("stable", "stable_adversarial")
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        for experiment in rewards:
            for learner in learners:
                cfg = compose("config", overrides=[f"+experiment={experiment}", f"learner={learner}", "budget=smoke"])
                assert cfg.model.critic_arch == "conv" and cfg.algorithm.replay_buffer.enabled
                assert cfg.algorithm.actor_critic.invert_gradients == (learner == "stable_adversarial")
    # three runs, in this process (the launchers are the other tests' business): every reward trains
    # once, every learner at least once
    from calligraphy.run.training import train

    for n, (experiment, learner) in enumerate(
        [
            ("smoke", "stable_adversarial"),
            ("conditional_reward", "stable_adversarial"),
            ("ablation_cosine_ddpg", "stable"),
        ]
    ):
        overrides = [f"+experiment={experiment}", f"learner={learner}", "budget=smoke", *FEW, *FAST]
        with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
            cfg = compose("config", overrides=overrides)
        summary = train(cfg, tmp_path / str(n), overrides=overrides)
        assert summary["ac_iterations"] > 0
        saved = yaml.safe_load((tmp_path / str(n) / "config.yaml").read_text())
        assert (saved["experiment"], saved["recipe"]) == (experiment, learner)


def test_one_gpu_launcher_runs_the_smoke_sweep(tmp_path):
    """hydra/launcher=one_gpu (conf/hydra/launcher/): joblib's processes, several runs at a time."""
    multirun("+sweep=smoke", "hydra/launcher=one_gpu", "hydra.launcher.n_jobs=2", *FEW, f"hydra.sweep.dir={tmp_path}")
    folders = run_folders(tmp_path)
    assert sorted(folders) == [0, 1]
    assert {experiment_and_seed(d) for d in folders.values()} == {("smoke", 0), ("smoke", 1)}
    assert all(d.name.startswith(f"{n}_smoke_") for n, d in folders.items())  # the folder names the experiment
    assert (tmp_path / "multirun.yaml").is_file()


def test_runs_sharing_one_gpu_cap_their_memory():
    from calligraphy.run.training import gpu_share

    joblib = {"_target_": "hydra_plugins.hydra_joblib_launcher.joblib_launcher.JoblibLauncher", "n_jobs": 5}
    assert gpu_share("auto", joblib) == 0.19
    assert gpu_share("auto", {**joblib, "n_jobs": 1}) is None
    assert gpu_share("auto", {"_target_": "hydra._internal.core_plugins.basic_launcher.BasicLauncher"}) is None
    assert gpu_share(0.3, joblib) == 0.3 and gpu_share(None, joblib) is None
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        cfg = compose("config", overrides=["+sweep=fidelity", "hydra/launcher=one_gpu"], return_hydra_config=True)
    assert cfg.hydra.launcher.n_jobs == 5 and "Joblib" in cfg.hydra.launcher._target_
    assert gpu_share(cfg.run.gpu_memory_fraction, cfg.hydra.launcher) == 0.19


def test_memory_cap_names_the_card_when_the_device_names_none(monkeypatch):
    """device=cuda (and auto) carry no index, and torch's set_per_process_memory_fraction refuses a device
    without one: the cap goes to the current card's index. The stand-in checks its device argument exactly
    as torch does (torch.cuda._utils._get_device_index), so it fails where the real call would."""
    import torch
    from torch.cuda._utils import _get_device_index

    from calligraphy.run.training import cap_gpu_memory

    caps = []
    monkeypatch.setattr(torch.cuda, "current_device", lambda: 0)
    monkeypatch.setattr(
        torch.cuda, "set_per_process_memory_fraction", lambda f, d=None: caps.append((f, _get_device_index(d)))
    )
    cap_gpu_memory(0.19, torch.device("cuda"))
    cap_gpu_memory(0.3, torch.device("cuda", 1))
    cap_gpu_memory(0.5, torch.device("cpu"))
    assert caps == [(0.19, 0), (0.3, 1)]


def test_slurm_launcher_config_resolves_as_a_cluster_gets_it():
    """The command of README's "Sweeps and launchers" for a Slurm cluster: one GPU per job, the partition
    and the time limit reach submitit's executor parameters, and every job of the sweep is in the array."""
    overrides = [
        "+sweep=fidelity",
        "hydra/launcher=submitit_slurm",
        "hydra.launcher.partition=gpu",
        "hydra.launcher.gpus_per_task=1",
        "hydra.launcher.tasks_per_node=1",
        "hydra.launcher.cpus_per_task=8",
        "hydra.launcher.timeout_min=60",
        "hydra.launcher.array_parallelism=15",
    ]
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        cfg = compose("config", overrides=overrides, return_hydra_config=True)
    launcher = cfg.hydra.launcher
    assert launcher._target_.endswith("SlurmLauncher")
    assert (launcher.partition, launcher.gpus_per_task, launcher.timeout_min, launcher.cpus_per_task) == (
        "gpu",
        1,
        60,
        8,
    )
    # submitit's Slurm executor takes these keys: what the launcher passes on is the parameters minus its own
    from hydra_plugins.hydra_submitit_launcher.config import SlurmQueueConf
    from submitit.slurm.slurm import _make_sbatch_string

    params = {
        k: v
        for k, v in launcher.items()
        if k not in ("_target_", "submitit_folder", "name", "setup", "additional_parameters", "srun_args")
    }
    assert set(params) <= set(SlurmQueueConf.__dataclass_fields__)
    sbatch = _make_sbatch_string(
        command="python train.py",
        folder="/tmp/sweep/.submitit/%j",
        job_name="train",
        partition=launcher.partition,
        time=launcher.timeout_min,
        gpus_per_task=launcher.gpus_per_task,
        cpus_per_task=launcher.cpus_per_task,
        ntasks_per_node=launcher.tasks_per_node,
        array_parallelism=launcher.array_parallelism,
        map_count=15,
    )
    for line in (
        "#SBATCH --partition=gpu",
        "#SBATCH --gpus-per-task=1",
        "#SBATCH --time=60",
        "#SBATCH --cpus-per-task=8",
        "#SBATCH --array=0-14%15",
    ):
        assert line in sbatch, line


def test_submitit_local_runs_the_smoke_sweep(tmp_path):
    # the smoke sweep cut to its seed 1: one job through submitit (several at once: the one_gpu test)
    multirun(
        "+sweep=smoke",
        "hydra.sweeper.params.seed=1",
        "hydra/launcher=submitit_local",
        "hydra.launcher.timeout_min=5",
        "hydra.launcher.cpus_per_task=1",
        *FEW,
        f"hydra.sweep.dir={tmp_path}",
    )
    folders = run_folders(tmp_path)  # the run folders sit next to submitit's own .submitit/
    assert sorted(folders) == [0]
    assert {experiment_and_seed(d) for d in folders.values()} == {("smoke", 1)}
    assert list((tmp_path / ".submitit").glob("*/*_log.out"))  # the job ran through submitit


def test_every_experiment_runs_at_the_smoke_budget(tmp_path, script):
    shipped = {p.stem for p in (ROOT / "conf" / "experiment").glob("*.yaml")}
    assert shipped == EXPERIMENTS, (
        f"missing: {sorted(EXPERIMENTS - shipped)}, unlisted: {sorted(shipped - EXPERIMENTS)}"
    )
    # this test is about every experiment composing, building and training to a finished run folder, through
    # Hydra's basic launcher, which runs the jobs one after the other in its own process: this one
    res = script("train.py", "-m", "+experiment=glob(*)", "budget=smoke", *FEW, *FAST, f"hydra.sweep.dir={tmp_path}")
    assert res.returncode == 0, res.stderr[-3000:]
    folders = run_folders(tmp_path)
    assert sorted(folders) == list(range(len(shipped)))
    assert {experiment_and_seed(d)[0] for d in folders.values()} == shipped
