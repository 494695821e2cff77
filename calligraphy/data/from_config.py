"""The data set a config names: the built-in strokes (split, classes, preprocessing) or a user's folder."""

from __future__ import annotations

from calligraphy.config.values import plain
from calligraphy.data.dataset import StrokeDataset
from calligraphy.data.folder import load_image_folder


def make_dataset(data_cfg, split: str):
    d = plain(data_cfg)
    if d.get("folder"):
        if split != "train":
            return None  # a user's folder is all training data
        return load_image_folder(
            d["folder"],
            classes=d.get("classes"),
            resolution=d["resolution"],
            normalisation=d["normalisation"],
            margin=d["margin"],
        )
    return StrokeDataset(
        classes=d["classes"],
        split=split,
        max_per_class=d["max_per_class"],
        test_fraction=d["test_fraction"],
        seed=d["seed"],
        resolution=d["resolution"],
        normalisation=d["normalisation"],
        margin=d["margin"],
    )
