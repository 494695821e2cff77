"""``StrokeSource``: the images and labels ``envs.CalligraphyEnv`` draws its states from; torch alone,
so a data set can hand itself over without loading TorchRL."""

from __future__ import annotations

import torch


class StrokeSource:
    """Images and labels the env draws its states from (any (N, 1, H, W) tensor with labels)."""

    def __init__(self, images: torch.Tensor, labels: torch.Tensor, class_names: tuple[str, ...]):
        if images.dim() != 4 or images.shape[1] != 1:
            raise ValueError(f"stroke images must be (N, 1, H, W), got {tuple(images.shape)}")
        if len(images) == 0:
            raise ValueError("the stroke source holds no images")
        if labels.shape != (images.shape[0],):
            raise ValueError(f"labels must be ({images.shape[0]},), got {tuple(labels.shape)}")
        self.images, self.labels, self.class_names = images.float(), labels.long(), tuple(class_names)
