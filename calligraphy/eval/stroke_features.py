"""A stroke-feature extractor for FID/KID (design.md 5): a small CNN classifier on the stroke images.

Why: ~600 images a class cannot fill a 2048-d Inception covariance, and Inception was never shown a
brush stroke.  A classifier trained on the training strokes gives 64- to 128-d features that are
about strokes and can be estimated from a few hundred images.  The features are the pre-activation
output of the layer before the class head (pre-ReLU, so no dimension is dead and the covariance
stays full rank).

Images are fed as the data set stores them (ink = 1, in [0, 1]); the network learns from them, so
no colour convention applies here (the Inception one is in inception.py).

The extractor is cached under ``cache_dir`` keyed by the data set's settings and a digest of its
images, so every evaluation of a data set uses the same network (FID values across runs are only
comparable under one extractor).
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from pathlib import Path

import torch
from torch import nn
from torch.nn import functional as F

from calligraphy.core.cache import read_cached
from calligraphy.core.checkpoint import save_atomic
from calligraphy.data.settings import dataset_settings  # re-exported: the caches' key of a data set

__all__ = [
    "StrokeClassifier",
    "StrokeFeatures",
    "dataset_settings",
    "load_or_train_stroke_features",
    "train_stroke_classifier",
]

FORMAT = 1  # bump when the architecture or the training recipe changes: old caches are then ignored


class StrokeClassifier(nn.Module):
    """Three conv blocks (32 -> 16 -> 8 -> 4 px at 32x32 input), a ``feature_dim`` layer, the class head.

    Width 16 trains the six default classes to ~99% test accuracy in ~12 s on 2 CPU cores; wider
    nets gained nothing measurable."""

    def __init__(self, n_classes: int, feature_dim: int = 128, width: int = 16):
        super().__init__()
        if not 64 <= feature_dim <= 128:
            raise ValueError(f"feature_dim must be in [64, 128] (design.md 5), got {feature_dim}")
        if n_classes < 2:
            raise ValueError(f"need at least 2 classes, got {n_classes}")
        self.n_classes, self.feature_dim, self.width = int(n_classes), int(feature_dim), int(width)
        w = width

        def block(c_in, c_out):
            return nn.Sequential(
                nn.Conv2d(c_in, c_out, 3, padding=1),
                nn.BatchNorm2d(c_out),
                nn.ReLU(inplace=True),
                nn.Conv2d(c_out, c_out, 3, padding=1),
                nn.BatchNorm2d(c_out),
                nn.ReLU(inplace=True),
                nn.MaxPool2d(2),
            )

        self.trunk = nn.Sequential(block(1, w), block(w, 2 * w), block(2 * w, 4 * w), nn.AdaptiveAvgPool2d(4))
        self.embed = nn.Linear(4 * w * 16, feature_dim)
        self.head = nn.Sequential(nn.ReLU(), nn.Dropout(0.3), nn.Linear(feature_dim, n_classes))

    def features(self, x: torch.Tensor) -> torch.Tensor:
        return self.embed(self.trunk(x).flatten(1))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.head(self.features(x))


class StrokeFeatures(nn.Module):
    """(N, 1, H, W) stroke images in [0, 1] (ink = 1) -> (N, feature_dim) float32 features, in eval
    mode, without gradients, ``chunk_size`` images at a time.  ``meta`` holds the training record."""

    def __init__(self, classifier: StrokeClassifier, chunk_size: int = 512, meta: dict | None = None):
        super().__init__()
        self.classifier = classifier.eval()
        for p in self.classifier.parameters():
            p.requires_grad_(False)
        self.num_features = classifier.feature_dim
        self.chunk_size = int(chunk_size)
        self.meta = dict(meta or {})
        self.cache_key = f"stroke-features/{self.meta.get('key', 'untracked')}"

    def train(self, mode: bool = True) -> "StrokeFeatures":
        # a feature extractor for metrics: BatchNorm and dropout stay in eval mode whatever the caller does
        super().train(mode)
        self.classifier.eval()
        return self

    @torch.no_grad()
    def _run(self, x: torch.Tensor, fn) -> torch.Tensor:
        if x.ndim != 4 or x.shape[1] != 1:
            raise ValueError(f"expected (N, 1, H, W) stroke images, got shape {tuple(x.shape)}")
        device = next(self.classifier.parameters()).device
        out = [fn(x[i : i + self.chunk_size].to(device).float()) for i in range(0, len(x), self.chunk_size)]
        return torch.cat(out) if out else torch.zeros(0, self.num_features, device=device)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self._run(x, self.classifier.features)

    def predict(self, x: torch.Tensor) -> torch.Tensor:
        """(N,) predicted labels."""
        return self._run(x, lambda c: self.classifier(c).argmax(1))

    def accuracy(self, images: torch.Tensor, labels: torch.Tensor) -> float:
        return float((self.predict(images).cpu() == labels.cpu()).float().mean()) if len(labels) else float("nan")


def _shift(x: torch.Tensor, max_shift: int, gen: torch.Generator) -> torch.Tensor:
    """Random integer translations of up to ``max_shift`` px (zero padding): the crop normalisation
    centres strokes, but written strokes sit a pixel or two off, and the features should not care."""
    if max_shift <= 0:
        return x
    n, _, h, w = x.shape
    pad = F.pad(x, (max_shift,) * 4)
    dy = torch.randint(0, 2 * max_shift + 1, (n,), generator=gen)
    dx = torch.randint(0, 2 * max_shift + 1, (n,), generator=gen)
    rows = (dy[:, None] + torch.arange(h)[None]).view(n, 1, h, 1).expand(n, 1, h, w + 2 * max_shift)
    out = pad.gather(2, rows)
    cols = (dx[:, None] + torch.arange(w)[None]).view(n, 1, 1, w).expand(n, 1, h, w)
    return out.gather(3, cols)


def train_stroke_classifier(
    images: torch.Tensor,
    labels: torch.Tensor,
    n_classes: int,
    epochs: int = 6,
    seed: int = 0,
    feature_dim: int = 128,
    width: int = 16,
    batch_size: int = 64,
    lr: float = 3e-3,
    max_shift: int = 2,
    device: str = "cpu",
) -> StrokeClassifier:
    """Train a ``StrokeClassifier`` with AdamW + one-cycle LR and shift augmentation; returns it in
    eval mode.  Deterministic on CPU for a given seed."""
    if len(images) != len(labels) or len(images) == 0:
        raise ValueError(f"need as many labels as images (and some), got {len(images)} and {len(labels)}")
    torch.manual_seed(seed)  # the initial weights and dropout draw from the global stream
    gen = torch.Generator().manual_seed(seed)
    net = StrokeClassifier(n_classes, feature_dim, width).to(device)
    x_all, y_all = images.float().cpu(), labels.long().cpu()
    steps_per_epoch = (len(x_all) + batch_size - 1) // batch_size
    opt = torch.optim.AdamW(net.parameters(), lr=lr, weight_decay=1e-4)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=lr, total_steps=epochs * steps_per_epoch)
    net.train()
    for _ in range(epochs):
        perm = torch.randperm(len(x_all), generator=gen)
        for i in range(0, len(perm), batch_size):
            idx = perm[i : i + batch_size]
            if len(idx) < 2:  # BatchNorm needs two samples
                continue
            x = _shift(x_all[idx], max_shift, gen).to(device)
            loss = F.cross_entropy(net(x), y_all[idx].to(device), label_smoothing=0.05)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            sched.step()
    return net.eval()


# -- cache ------------------------------------------------------------------------------------------
def _held_out(dataset):
    """The matching test split of a built-in training split (None for other data sets)."""
    if getattr(dataset, "split", None) != "train" or not hasattr(dataset, "oracle_waypoints"):
        return None
    kwargs = {
        k: getattr(dataset, k)
        for k in ("max_per_class", "test_fraction", "seed", "resolution", "normalisation", "margin")
    }
    return type(dataset)(classes=dataset.classes, split="test", **kwargs)


def _load_cached(path: Path, device: str) -> StrokeFeatures | None:
    """The extractor cached at ``path``; None where there is none or it is damaged (said, and rebuilt)."""
    built = {}

    def build(blob) -> None:  # a blob of other keys or shapes fails here, and is rebuilt
        cfg = blob["config"]
        net = StrokeClassifier(cfg["n_classes"], cfg["feature_dim"], cfg["width"])
        net.load_state_dict(blob["state_dict"])
        built["net"], built["meta"] = net, dict(blob["meta"], path=str(path), loaded=True)

    if read_cached(path, build) is None:
        return None
    return StrokeFeatures(built["net"], meta=built["meta"]).to(device)


def _train_meta(extractor: StrokeFeatures, dataset, test, key: str, settings: dict, recipe: dict, seconds: float):
    return {
        "key": key,
        "data": settings,
        "recipe": recipe,
        "train_seconds": round(seconds, 2),
        "train_accuracy": round(extractor.accuracy(dataset.images, dataset.labels), 4),
        "test_accuracy": round(extractor.accuracy(test.images, test.labels), 4) if test is not None else None,
        "n_test": len(test.labels) if test is not None else 0,
        "torch": str(torch.__version__),
    }


def load_or_train_stroke_features(
    dataset,
    cache_dir: str | os.PathLike,
    feature_dim: int = 128,
    epochs: int = 6,
    seed: int = 0,
    width: int = 16,
    test_dataset=None,
    device: str = "cpu",
) -> StrokeFeatures:
    """The stroke-feature extractor of ``dataset`` (the training images): loaded from ``cache_dir``
    when one with the same settings was trained before, else trained and saved there.

    ``meta`` records the settings, the training time and the accuracy on the training images and
    on ``test_dataset`` (default: the built-in data set's test split with the same settings).
    """
    settings = dataset_settings(dataset)
    recipe = {
        "format": FORMAT,
        "feature_dim": int(feature_dim),
        "width": int(width),
        "epochs": int(epochs),
        "seed": int(seed),
    }
    key = hashlib.sha256(json.dumps({"data": settings, "recipe": recipe}, sort_keys=True).encode()).hexdigest()[:16]
    path = Path(cache_dir) / f"stroke_features_{key}.pt"
    cached = _load_cached(path, device)
    if cached is not None:
        return cached

    start = time.perf_counter()
    net = train_stroke_classifier(
        dataset.images,
        dataset.labels,
        len(dataset.classes),
        epochs=epochs,
        seed=seed,
        feature_dim=feature_dim,
        width=width,
        device=device,
    )
    train_seconds = time.perf_counter() - start
    extractor = StrokeFeatures(net)
    test = test_dataset if test_dataset is not None else _held_out(dataset)
    meta = _train_meta(extractor, dataset, test, key, settings, recipe, train_seconds)
    cfg = {"n_classes": net.n_classes, "feature_dim": net.feature_dim, "width": net.width}
    state = {k: v.detach().cpu() for k, v in net.state_dict().items()}
    # atomic: a crash (or a second process) never leaves a half-written extractor under the final name
    save_atomic({"config": cfg, "state_dict": state, "meta": meta}, path)
    return StrokeFeatures(net, meta=dict(meta, path=str(path), loaded=False))
