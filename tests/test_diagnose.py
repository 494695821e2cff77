"""The critic-fit diagnostic runs end to end (tiny sizes) and reports one row per critic."""

import pytest

from calligraphy.tools.diagnose import ActionEmbeddingCritic, critic_fit


def test_critic_fit_reports_both_critics():
    rows = critic_fit(samples=128, held_out=64, steps=5, batch=16, seed=0)
    assert [r["critic"] for r in rows] == ["paper (5 FC on image + action)", "action embedding"]
    assert all(r["held_out_r2"] < 1.0 and r["steps"] == 5 for r in rows)


def test_action_embedding_critic_shape():
    import torch

    out = ActionEmbeddingCritic()(torch.rand(3, 1, 32, 32), torch.rand(3, 18))
    assert out.shape == (3, 1)


def test_learning_probe_rows():
    from calligraphy.tools.diagnose import learning_probe

    rows = list(
        learning_probe(
            ["+experiment=ablation_cosine_ddpg", "learner=stable", "budget=smoke", "device=cpu"],
            iterations=4,
            every=2,
            strokes=20,
        )
    )
    assert [r["iteration"] for r in rows] == [0, 2, 4]
    assert all(0 <= r["iou"] <= 1 and 0 <= r["saturated"] <= 1 for r in rows)
    assert rows[0]["critic_loss"] != rows[0]["critic_loss"]  # NaN: the untrained actor has no critic loss yet


def test_discriminator_labels_rows(tmp_path):
    """On a smoke run of the paper's reward: one row per label, each other class compared with its own;
    a cosine-reward run (no discriminator reward) is refused with a message that says why."""
    from calligraphy.config.compose import compose_config
    from calligraphy.run.training import train
    from calligraphy.tools.diagnose import discriminator_labels

    def smoke_run(name, *overrides):
        cfg = compose_config(
            [*overrides, "budget=smoke", "device=cpu", "logger=none", "eval.at_end=false", "run.progress=false"]
        )
        train(cfg, tmp_path / name)
        return tmp_path / name

    rows = discriminator_labels(smoke_run("paper", "+experiment=paper"), per_class=8)
    assert len(rows) == 6 and rows[0]["label"].startswith("j ")
    for r in rows:
        assert len(r["other_minus_own"]) == 5 and r["label"] not in r["other_minus_own"]
        assert r["outscored_by"] == [k for k, v in r["other_minus_own"].items() if v > 0]
    with pytest.raises(ValueError, match="class-conditional D"):
        discriminator_labels(smoke_run("cosine", "+experiment=ablation_cosine_ddpg"), per_class=8)
