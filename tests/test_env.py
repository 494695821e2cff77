import pytest
import torch
from tensordict import TensorDict
from torchrl.envs.utils import check_env_specs

from calligraphy.data import StrokeDataset
from envs import CalligraphyEnv, ServoModel, WriterConfig
from envs.env import StrokeSource


def small_source(n=20, classes=("a", "b", "c")):
    g = torch.Generator().manual_seed(0)
    return StrokeSource((torch.rand(n, 1, 32, 32, generator=g) > 0.8).float(), torch.arange(n) % len(classes), classes)


def test_check_env_specs(device):
    env = CalligraphyEnv(batch_size=8, device=device, source=small_source())
    check_env_specs(env)


def test_env_takes_the_builtin_data_set_as_a_source():
    env = CalligraphyEnv(source=StrokeDataset(split="train").as_source())
    assert env.class_names == ("横", "捺", "竖提", "撇", "横撇/横钩", "点")
    td = env.reset()
    assert td["observation"].shape == (64, 1, 32, 32)
    check_env_specs(env)


def test_env_without_a_source_is_refused():
    with pytest.raises(ValueError, match="source must be a StrokeSource"):
        CalligraphyEnv()


def test_single_step_writes_and_is_done(device):
    env = CalligraphyEnv(batch_size=4, device=device, source=small_source())
    td = env.reset()
    td["action"] = torch.full((4, 18), 0.5, device=device)
    td["action"][:, 0::3] = torch.linspace(0.2, 0.8, 6, device=device)
    out = env.step(td)["next"]
    assert out["done"].all() and out["terminated"].all()
    assert out["written"].sum() > 0
    assert torch.equal(out["observation"], td["observation"])
    assert out["reward"].shape == (4, 1)


def test_same_seed_same_images(device):
    writer = WriterConfig(servo=ServoModel(noise_deg=1.0))  # randomness in states and in the servos

    def run(seed):
        env = CalligraphyEnv(batch_size=6, device=device, source=small_source(), writer=writer, seed=seed)
        torch.manual_seed(123)  # the random policy of rollout draws from torch's global generator
        return env.rollout(3, break_when_any_done=False)

    a, b, c = run(5), run(5), run(6)
    assert torch.equal(a["next", "written"], b["next", "written"])
    assert torch.equal(a["observation"], b["observation"])
    assert not torch.equal(a["observation"], c["observation"])


@pytest.mark.parametrize("path", ["fast", "camera"])
def test_rng_state_restores_every_draw(device, path):
    """What a checkpoint keeps of the env (``rng_state``): restored, the next steps draw the same states,
    servo noise and camera noise, so a resumed run writes what the uninterrupted one would have."""
    from envs.camera import CameraConfig

    writer = WriterConfig(path=path, servo=ServoModel(noise_deg=1.0), camera=CameraConfig(board_resolution=64))
    env = CalligraphyEnv(batch_size=3, device=device, source=small_source(), writer=writer, seed=1)
    action = torch.full((3, 18), 0.5, device=device)
    action[:, 0::3] = torch.linspace(0.2, 0.8, 6, device=device)

    def steps():
        out = []
        for _ in range(2):
            td = env.reset()
            td["action"] = action
            out.append(env.step(td)["next"]["written"].clone())
        return out

    env.step(env.reset().set("action", action))  # move every generator off its seed first
    saved = env.rng_state()
    first = steps()
    env.set_rng_state(saved)
    again = steps()
    assert all(torch.equal(a, b) for a, b in zip(first, again))
    assert not torch.equal(first[0], first[1]) or path == "fast"  # the camera's noise moves between draws


def test_given_states_are_used(device):
    src = small_source()
    env = CalligraphyEnv(batch_size=3, device=device, source=src)
    states = torch.zeros(3, 1, 32, 32, device=device)
    states[:, :, 10:20, 5:25] = 1
    td = env.reset(TensorDict({"observation": states, "label": torch.tensor([0, 1, 2], device=device)}, batch_size=[3]))
    assert torch.equal(td["observation"], states)
    assert td["label"].tolist() == [0, 1, 2]


def test_bad_input_is_named():
    env = CalligraphyEnv(batch_size=2, source=small_source())
    td = env.reset()
    td["action"] = torch.rand(2, 12)
    with pytest.raises(ValueError, match="shape"):
        env.step(td)
    td["action"] = torch.rand(2, 18) + 1.0
    with pytest.raises(ValueError, match="outside"):
        env.step(td)
    with pytest.raises(ValueError, match="unknown reward"):
        CalligraphyEnv(batch_size=2, source=small_source(), reward="l2")
    with pytest.raises(ValueError, match="resolution"):
        CalligraphyEnv(batch_size=2, source=small_source(), writer=WriterConfig(resolution=64))


def test_unknown_stroke_class_is_named():
    with pytest.raises(ValueError, match="unknown stroke class"):
        StrokeDataset(classes=("j", "xx"))


def test_layers_import_only_downwards():
    """envs/ knows nothing of learning and losses/ nothing of the robot: the architecture's import rule."""
    import ast
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    forbidden = {"envs": ("calligraphy", "losses"), "losses": ("calligraphy", "envs")}
    for package, banned in forbidden.items():
        for path in (root / package).rglob("*.py"):
            for node in ast.walk(ast.parse(path.read_text())):
                names = (
                    [a.name for a in node.names]
                    if isinstance(node, ast.Import)
                    else [node.module or ""]
                    if isinstance(node, ast.ImportFrom) and node.level == 0
                    else []
                )
                for name in names:
                    assert name.split(".")[0] not in banned, f"{path.relative_to(root)} imports {name}"
