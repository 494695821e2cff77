from pathlib import Path

from omegaconf import OmegaConf

from envs import WriterConfig

ROOT = Path(__file__).resolve().parents[1]


def test_robot_yaml_matches_the_dataclass_defaults():
    """conf/robot/default.yaml documents every value; it must be the code's defaults, not drift from them."""
    values = OmegaConf.to_container(OmegaConf.load(ROOT / "conf/robot/default.yaml"), resolve=True)
    assert WriterConfig.from_dict(values) == WriterConfig()


def test_ci_runs_the_readme_commands():
    readme = (ROOT / "README.md").read_text()
    ci = (ROOT / ".ci/run").read_text().splitlines()
    for marker in ("# --- the README's install command ---", "# --- the README's test command ---"):
        command = ci[ci.index(marker) + 1].strip()
        assert command in readme, f"README lacks CI's command {command!r}"


def test_run_folder_names_pass_back_as_overrides():
    """A run folder is named by its overrides; its path must parse, unquoted, as resume=<folder>."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    sep = OmegaConf.load(ROOT / "conf/config.yaml").hydra.job.config.override_dirname
    name = f"algorithm.actor_lr{sep.kv_sep}0.0001{sep.item_sep}seed{sep.kv_sep}1"
    folder = f"multirun/table2/2026-12-13_10-00-00/3_paper_{name}"
    (override,) = OverridesParser.create().parse_overrides([f"resume={folder}"])
    assert override.value() == folder
