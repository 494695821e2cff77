from pathlib import Path

import pytest
from omegaconf import OmegaConf

from calligraphy.config.schema import CROP_MARGIN, DataConfig
from envs import WriterConfig

ROOT = Path(__file__).resolve().parents[1]


def test_robot_yaml_matches_the_dataclass_defaults():
    """conf/robot/default.yaml documents every value; it must be the code's defaults, not drift from them."""
    values = OmegaConf.to_container(OmegaConf.load(ROOT / "conf/robot/default.yaml"), resolve=True)
    assert values.pop("defaults") == [
        "schema",
        "_self_",
    ]  # typed by the dataclass itself (calligraphy/config/schema.py)
    assert WriterConfig.from_dict(values) == WriterConfig()
    schema = OmegaConf.to_container(OmegaConf.structured(WriterConfig))
    assert OmegaConf.to_container(OmegaConf.merge(schema, values)) == schema | values  # no key left out or added


def test_data_yaml_margin_is_the_codes_crop_margin():
    """conf/data/default.yaml documents data.margin; the code crops with CROP_MARGIN where no config
    says (a fit without a run, a user's folder, a character's crop frame): one value, not two."""
    assert OmegaConf.load(ROOT / "conf/data/default.yaml").margin == CROP_MARGIN == DataConfig.margin


def test_typed_configs_refuse_a_misspelt_key_or_a_wrong_type():
    """The groups' schemas (calligraphy/config/schema.py): Hydra refuses the override when it composes."""
    from hydra import compose, initialize_config_dir
    from hydra.errors import ConfigCompositionException

    from calligraphy.config.check import ConfigError, check_config

    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        for bad in (
            "algorithm.batch_size=sixty",
            "algorithm.gan.d_step=2",
            "model.embed_dim=1.5",
            "robot.brush.r_min=wide",
            "data.max_per_class=many",
            "algorithm.replay_buffer.enabled=maybe",
        ):
            with pytest.raises(ConfigCompositionException):
                compose("config", overrides=[bad])
        for added in ("+algorithm.actor_critic.warmup=5", "+robot.brush.bristles=100"):  # Hydra lets "+" add a key ...
            with pytest.raises(ConfigError, match=added.split("=")[0].lstrip("+").split(".", 1)[1].replace(".", r"\.")):
                check_config(compose("config", overrides=[added]))  # ... the schema check before a run refuses it
        cfg = compose("config", overrides=["+experiment=supervised", "algorithm.fit.steps=50"])
        assert cfg.algorithm.fit.steps == 50 and cfg.algorithm.fit.lr == 0.05  # the rest from FitConfig, typed
        assert compose("config").algorithm.pathwise is None  # only algorithm=pathwise has the section
        with pytest.raises(ConfigCompositionException):  # an optional section is typed once an algorithm sets it
            compose("config", overrides=["+experiment=pathwise", "algorithm.pathwise.d_steps=two"])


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


def test_a_config_is_composed_and_checked_before_torch_loads():
    """train.py refuses a bad value at once: the schemas (envs.config, calligraphy/config/fit.py) and
    the checks load without torch, Warp or OpenCV."""
    import subprocess
    import sys

    code = (
        "import sys\n"
        "from hydra import compose, initialize_config_dir\n"
        "from calligraphy.config.check import ConfigError, check_schema\n"
        f"with initialize_config_dir(config_dir={str(ROOT / 'conf')!r}, version_base='1.3'):\n"
        "    check_schema(compose('config', overrides=['+experiment=supervised']))\n"
        "heavy = sorted(m for m in ('torch', 'warp', 'cv2', 'torchrl') if m in sys.modules)\n"
        "assert not heavy, heavy\n"
    )
    res = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr[-2000:]
