"""The shipped writers (calligraphy/pretrained/): safetensors + JSON, loaded by name, writing at the
fidelity their cards state, and refusing a damaged or foreign file in one line."""

import json
import shutil
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch
from omegaconf import OmegaConf

from calligraphy import load_policy
from calligraphy.core.run_files import RunFolderError
from calligraphy.data.records import load_records
from calligraphy.eval.writer import main as eval_writer
from calligraphy.eval.writer import writer_fidelity
from calligraphy.nets.policy import load_run_policy
from calligraphy.nets.pretrained import (
    CONFIG_JSON,
    WEIGHTS,
    load_pretrained,
    read_card,
    save_pretrained,
    shipped_writers,
)
from calligraphy.nets.writers import DEFAULT_CHARACTER_WRITER, DEFAULT_WRITER
from calligraphy.writing.from_config import writer_of
from calligraphy.writing.stroke import write_stroke

SHIPPED = shipped_writers()


def test_the_default_writers_ship():
    assert {DEFAULT_WRITER, DEFAULT_CHARACTER_WRITER, "best"} <= set(SHIPPED)
    assert set(load_policy(DEFAULT_CHARACTER_WRITER).classes) >= set(load_policy(DEFAULT_WRITER).classes)


@pytest.mark.parametrize("name", sorted(SHIPPED))
def test_shipped_writer_writes_at_its_cards_fidelity(name):
    """The card's subset figure re-measured from the file: a retrained or damaged file cannot pass as this one."""
    card = read_card(SHIPPED[name])
    policy = load_policy(name)
    assert policy.ac_iteration > 0 and list(policy.classes) == list(card["fidelity_per_class"])
    measured = writer_fidelity(policy, card["subset"]["per_class"])["all"]
    assert measured["n"] == card["subset"]["n"]
    assert measured["iou"] == pytest.approx(card["subset"]["fidelity_iou"], abs=0.002)


def test_saved_writer_acts_as_the_run_it_came_from(tiny_run, tmp_path):
    run_policy = load_run_policy(tiny_run)
    state = torch.load(tiny_run / "policy.pt", weights_only=True)
    folder = save_pretrained(state, tmp_path / "mine", {"command": "test"})
    images, labels = torch.rand(4, 1, 32, 32).round(), torch.zeros(4, dtype=torch.long)
    for loaded in (load_pretrained(folder), load_policy(folder)):
        torch.testing.assert_close(loaded(images, labels), run_policy(images, labels), rtol=0, atol=0)
        assert loaded.classes == run_policy.classes and loaded.fingerprint == run_policy.fingerprint
    assert load_policy(tiny_run).fingerprint == run_policy.fingerprint  # a run folder still loads by the same call


def test_damaged_or_foreign_writers_are_one_line(tmp_path):
    with pytest.raises(RunFolderError, match="no writer named 'bets'.*best"):
        load_policy("bets")
    bad = tmp_path / "bad"
    shutil.copytree(SHIPPED["best"], bad)
    (bad / WEIGHTS).write_bytes((bad / WEIGHTS).read_bytes()[:1000])  # a truncated download
    with pytest.raises(RunFolderError, match=f"{WEIGHTS} is corrupt or unreadable"):
        load_policy(bad)
    shutil.copy(SHIPPED["best"] / WEIGHTS, bad / WEIGHTS)
    meta = json.loads((bad / CONFIG_JSON).read_text())
    (bad / CONFIG_JSON).write_text(json.dumps({**meta, "format": "something-else/9"}))
    with pytest.raises(RunFolderError, match="not a writer of format"):
        load_policy(bad)
    (bad / CONFIG_JSON).write_text("{not json")
    with pytest.raises(RunFolderError, match=f"{CONFIG_JSON} is unreadable"):
        load_policy(bad)


def test_eval_writer_command_prints_the_subset_fidelity(capsys):
    card = read_card(SHIPPED["best"])
    assert eval_writer(["best", "--per-class", str(card["subset"]["per_class"]), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["fidelity_iou"] == pytest.approx(card["subset"]["fidelity_iou"], abs=0.002)


def test_write_config_without_checkpoint_takes_the_shipped_writer():
    cfg = OmegaConf.create({"checkpoint": None, "method": "policy", "character": None, "text": None, "strokes": None})
    assert writer_of(cfg) == DEFAULT_WRITER
    assert writer_of(OmegaConf.merge(cfg, {"character": "永"})) == DEFAULT_CHARACTER_WRITER  # every stroke type
    assert writer_of(OmegaConf.merge(cfg, {"method": "refine"})) is None  # refine starts from the medians
    assert writer_of(OmegaConf.merge(cfg, {"checkpoint": "runs/mine"})) == "runs/mine"


def readme_row(name: str, card: dict) -> str:
    """The README's row of a shipped writer, from its card: the figures there are the card's."""
    classes = " ".join(card["fidelity_per_class"])
    trained = f"`{card['command']}` at {card['commit']}, {card['trained_on']}, {card['training_wall_s']:,.0f} s"
    return f"| `{name}` | {classes} | {trained} | {card['fidelity_iou']:.3f} ({card['test_strokes']} strokes) |"


@pytest.mark.parametrize("name", sorted(SHIPPED))
def test_readme_states_each_writers_card(name):
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    assert readme_row(name, read_card(SHIPPED[name])) in readme


def test_a_stroke_written_by_the_shipped_writer_reads_no_data_set(tmp_path):
    """The shipped writer is its weights and config: writing a stroke image with it loads no stroke records."""
    image = tmp_path / "stroke.png"
    canvas = np.full((200, 200), 255, np.uint8)
    cv2.line(canvas, (40, 110), (165, 92), 0, 16)
    cv2.imwrite(str(image), canvas)
    load_records.cache_clear()
    result = write_stroke(DEFAULT_WRITER, image, stroke="j", out_dir=tmp_path / "o")
    assert load_records.cache_info().currsize == 0  # never called
    assert (
        result["iou"] > 0.8 and json.loads((tmp_path / "o" / "waypoints.json").read_text())["run"]["writer"] == "best"
    )
