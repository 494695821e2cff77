import json

from calligraphy.data import StrokeDataset
from calligraphy.tools import oracle
from envs import WriterConfig


def test_oracle_replay_reproduces_the_test_strokes():
    """Acceptance: the calibrated brush + spline beat the straight-disc ceiling (0.72) and reach 0.75."""
    ds = StrokeDataset(split="test")
    scores = oracle.replay(ds, WriterConfig())
    assert scores.mean().item() >= 0.75
    rows = oracle.per_class(ds, scores)
    assert set(rows) == {"j", "l", "h", "s", "e", "k"}
    assert all(r["mean_iou"] > 0.55 for r in rows.values())


def test_oracle_cli_json(capsys):
    oracle.main(["--json", "--classes", "k"])
    out = json.loads(capsys.readouterr().out)
    assert set(out["per_class"]) == {"k"} and 0.0 < out["mean_iou"] <= 1.0


def test_show_writes_pngs(tmp_path):
    import cv2

    from calligraphy.tools import show

    show.main(["--out", str(tmp_path), "--per-class", "4"])
    for name in ("dataset.png", "oracle.png", "random.png"):
        image = cv2.imread(str(tmp_path / name), cv2.IMREAD_GRAYSCALE)
        assert image is not None and image.min() == 0 and image.max() == 255
