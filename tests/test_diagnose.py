"""The critic-fit diagnostic runs end to end (tiny sizes) and reports one row per critic."""

from calligraphy.diagnose import ActionEmbeddingCritic, critic_fit


def test_critic_fit_reports_both_critics():
    rows = critic_fit(samples=128, held_out=64, steps=5, batch=16, seed=0)
    assert [r["critic"] for r in rows] == ["paper (5 FC on image + action)", "action embedding"]
    assert all(r["held_out_r2"] < 1.0 and r["steps"] == 5 for r in rows)


def test_action_embedding_critic_shape():
    import torch

    out = ActionEmbeddingCritic()(torch.rand(3, 1, 32, 32), torch.rand(3, 18))
    assert out.shape == (3, 1)


def test_learning_probe_rows():
    from calligraphy.diagnose import learning_probe

    rows = list(learning_probe(["+experiment=ablation_cosine_ddpg", "learner=stable", "budget=smoke", "device=cpu"], iterations=4, every=2, strokes=20))
    assert [r["iteration"] for r in rows] == [0, 2, 4]
    assert all(0 <= r["iou"] <= 1 and 0 <= r["saturated"] <= 1 for r in rows)
    assert rows[0]["critic_loss"] != rows[0]["critic_loss"]  # NaN: the untrained actor has no critic loss yet
