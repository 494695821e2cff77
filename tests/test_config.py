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
