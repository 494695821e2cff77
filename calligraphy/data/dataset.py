"""The stroke data set the GAN and the actor train on: selection, split, images, oracle waypoints."""

from __future__ import annotations

from typing import Iterable, Sequence

import numpy as np
import torch

from calligraphy.config.schema import CROP_MARGIN
from calligraphy.data.raster import (
    NORMALISATIONS,
    flatten,
    half_widths_at,
    normalising_transform,
    rasterise,
    resample_polyline,
)
from calligraphy.data.records import DEFAULT_CLASSES, STROKE_TYPES, StrokeRecords, load_records, resolve_classes
from envs.source import StrokeSource

__all__ = ["SPLITS", "StrokeDataset", "select_strokes", "character_split"]

SPLITS = ("train", "test", "all")
SUPERSAMPLE = 8  # anti-aliasing factor for the training images
DT_SUPERSAMPLE = 4  # the half-width mask only needs its edge to within a fraction of a pixel

# Per-process caches, keyed by everything that changes the result, so that train and test (or a
# second data set with the same settings) do not rasterise a stroke twice.
_IMAGE_CACHE: dict[tuple, dict[int, np.ndarray]] = {}
_HALF_WIDTH_CACHE: dict[tuple, dict[int, np.ndarray]] = {}


def character_split(records: StrokeRecords, test_fraction: float, seed: int) -> np.ndarray:
    """(S,) bool, True for strokes whose character is in the test split.

    Each character goes to test or train as a whole, from a seeded permutation of all characters
    (so the split does not depend on which classes are chosen).
    """
    if not 0.0 <= test_fraction <= 1.0:
        raise ValueError(f"test_fraction must be in [0, 1], got {test_fraction}")
    chars, inverse = np.unique(records.char_codes, return_inverse=True)
    perm = np.random.default_rng(seed).permutation(len(chars))
    is_test_char = np.zeros(len(chars), bool)
    is_test_char[perm[: int(round(test_fraction * len(chars)))]] = True
    return is_test_char[inverse]


def select_strokes(
    records: StrokeRecords,
    classes: Sequence[str],
    split: str,
    max_per_class: int | None,
    test_fraction: float,
    seed: int,
) -> tuple[np.ndarray, np.ndarray]:
    """Record indices and labels: per class a seeded sample of ``max_per_class`` strokes (taken
    before the split, so train + test hold max_per_class), then those of the requested split."""
    if split not in SPLITS:
        raise ValueError(f"unknown split {split!r}; expected one of {SPLITS}")
    if max_per_class is not None and (int(max_per_class) != max_per_class or max_per_class < 1):
        raise ValueError(f"max_per_class must be a positive integer or None, got {max_per_class!r}")
    in_test = character_split(records, test_fraction, seed)
    idx_parts, label_parts = [], []
    for label, letter in enumerate(classes):
        cand = np.nonzero(records.type_codes == ord(letter))[0]
        if max_per_class is not None and len(cand) > max_per_class:
            # one stream per class, so a class's sample does not depend on the other classes chosen
            rng = np.random.default_rng([seed, ord(letter)])
            cand = np.sort(rng.choice(cand, int(max_per_class), replace=False))
        if split != "all":
            cand = cand[in_test[cand] == (split == "test")]
        idx_parts.append(cand)
        label_parts.append(np.full(len(cand), label, np.int64))
    return np.concatenate(idx_parts).astype(np.int64), np.concatenate(label_parts)


class StrokeDataset(torch.utils.data.Dataset):
    """Stroke images of the chosen classes.

    ``images`` (N, 1, H, W) float32 in {0, 1} (1 = ink), ``labels`` (N,) long indexing ``classes``.
    ``medians`` are the strokes' centre lines in the normalised image frame (u right, v down).
    Images are rasterised on first use and cached per process.
    """

    def __init__(
        self,
        classes: str | Iterable[str] = DEFAULT_CLASSES,
        split: str = "train",
        max_per_class: int | None = 600,
        test_fraction: float = 0.2,
        seed: int = 0,
        resolution: int = 32,
        normalisation: str = "crop",
        margin: float = CROP_MARGIN,
        record_indices: Sequence[int] | None = None,
    ):
        """``record_indices``: exactly these records, in this order (a character's strokes), instead
        of a selection by class and split; labels then index each record's type in ``classes``."""
        if normalisation not in NORMALISATIONS:
            raise ValueError(f"unknown normalisation {normalisation!r}; expected one of {NORMALISATIONS}")
        if not 0.0 <= margin < 0.5:
            raise ValueError(f"margin must be in [0, 0.5), got {margin}")
        if int(resolution) != resolution or resolution < 4:
            raise ValueError(f"resolution must be an integer >= 4, got {resolution!r}")
        self.records = load_records()
        self.classes = resolve_classes(classes)
        self.class_names = tuple(STROKE_TYPES[c].name for c in self.classes)
        self.split, self.max_per_class, self.test_fraction, self.seed = split, max_per_class, test_fraction, seed
        self.resolution, self.normalisation, self.margin = int(resolution), normalisation, float(margin)
        if record_indices is None:
            self.record_indices, labels = select_strokes(
                self.records, self.classes, split, max_per_class, test_fraction, seed
            )
        else:
            self.record_indices = np.asarray(record_indices, np.int64).reshape(-1)
            types = self.records.types[self.record_indices]
            unknown = sorted(set(types) - set(self.classes))
            if unknown:
                raise ValueError(f"records of types {unknown} are not among the classes {self.classes}")
            labels = np.array([self.classes.index(t) for t in types], np.int64)
        self.labels = torch.from_numpy(labels)
        self.chars = [self.records.chars[i] for i in self.record_indices.tolist()]
        self.stroke_index = self.records.stroke_index[self.record_indices].astype(int).tolist()
        self._polys = None
        self._transforms = None
        self._images = None

    def __len__(self) -> int:
        return len(self.record_indices)

    def __getitem__(self, i: int) -> tuple[torch.Tensor, torch.Tensor]:
        return self.images[i], self.labels[i]

    def __repr__(self) -> str:
        return (
            f"StrokeDataset(split={self.split!r}, n={len(self)}, classes={self.classes}, "
            f"resolution={self.resolution}, normalisation={self.normalisation!r})"
        )

    def counts(self) -> dict[str, int]:
        found = np.bincount(self.labels.numpy(), minlength=len(self.classes))
        return {c: int(n) for c, n in zip(self.classes, found)}

    # -- geometry in the normalised frame -------------------------------------------------------
    def _geometry(self) -> None:
        if self._polys is not None:
            return
        raw = flatten(self.records, self.record_indices)
        self._transforms = [normalising_transform(p, self.normalisation, self.margin) for p in raw]
        self._polys = [[p * s + (du, dv) for p in polys] for polys, (s, du, dv) in zip(raw, self._transforms)]

    @property
    def transforms(self) -> list[tuple[float, float, float]]:
        """Per stroke (scale, du, dv): image frame = scale * character box + (du, dv)."""
        self._geometry()
        return self._transforms

    @property
    def polygons(self) -> list[list[np.ndarray]]:
        """Flattened outlines, per stroke a list of (K, 2) (u, v) polygons in the image frame."""
        self._geometry()
        return self._polys

    @property
    def medians(self) -> list[np.ndarray]:
        """Per stroke its median as (M, 2) float32 (u, v) in the image frame, writing order."""
        self._geometry()
        out = []
        for i, (s, du, dv) in zip(self.record_indices.tolist(), self._transforms):
            m = self.records.median(i).astype(np.float64)
            uv = np.stack([m[:, 0] / 1024.0, (900.0 - m[:, 1]) / 1024.0], axis=1)
            out.append((uv * s + (du, dv)).astype(np.float32))
        return out

    # -- images ---------------------------------------------------------------------------------
    def _cached(self, cache: dict, key: tuple, compute) -> list[np.ndarray]:
        store = cache.setdefault(key, {})
        todo = [(k, i) for k, i in enumerate(self.record_indices.tolist()) if i not in store]
        if todo:
            self._geometry()
            for k, i in todo:
                store[i] = compute(k)
        return [store[i] for i in self.record_indices.tolist()]

    @property
    def images(self) -> torch.Tensor:
        if self._images is None:
            key = (self.resolution, self.normalisation, self.margin, SUPERSAMPLE)
            imgs = self._cached(
                _IMAGE_CACHE, key, lambda k: rasterise(self._polys[k], self.resolution, SUPERSAMPLE).astype(np.uint8)
            )
            arr = np.stack(imgs) if imgs else np.zeros((0, self.resolution, self.resolution), np.uint8)
            self._images = torch.from_numpy(arr.astype(np.float32)).unsqueeze(1)
        return self._images

    # -- oracle ---------------------------------------------------------------------------------
    def median_waypoints(self, n: int = 6) -> torch.Tensor:
        """(N, n, 2) medians resampled by arc length to n points (u, v)."""
        if n < 2:
            raise ValueError(f"need at least 2 waypoints, got {n}")
        pts = [resample_polyline(m, n) for m in self.medians]
        return torch.from_numpy(np.stack(pts).astype(np.float32)) if pts else torch.zeros(0, n, 2)

    def half_widths(self, n: int = 6, dt_resolution: int = 128, radius: float = 0.03) -> torch.Tensor:
        """(N, n) local half-width of the outline at each of n median waypoints, normalised units.

        Read from the distance transform of the outline rasterised at ``dt_resolution``: the
        maximum within ``radius`` (normalised) of the waypoint, since medians may sit off centre.
        """
        wps = self.median_waypoints(n).numpy()
        key = (self.normalisation, self.margin, n, int(dt_resolution), float(radius))

        def compute(k: int) -> np.ndarray:
            mask = rasterise(self._polys[k], int(dt_resolution), DT_SUPERSAMPLE)
            return half_widths_at(mask, wps[k], radius).astype(np.float32)

        hw = self._cached(_HALF_WIDTH_CACHE, key, compute)
        return torch.from_numpy(np.stack(hw)) if hw else torch.zeros(0, n)

    def as_source(self):
        """These strokes as the env's ``StrokeSource`` (what ``envs.CalligraphyEnv`` draws states from)."""
        return StrokeSource(self.images, self.labels, tuple(self.class_names))

    def oracle_waypoints(
        self,
        n: int = 6,
        r_min: float = 0.01,
        r_max: float = 0.2,
        dt_resolution: int = 128,
        radius: float = 0.03,
    ) -> torch.Tensor:
        """(N, n, 3) float32 (u, v, z) in [0, 1]: the median's waypoints, with z inverting the brush
        width law r = r_min + (r_max - r_min) * z at the outline's local half-width r."""
        if not r_max > r_min:
            raise ValueError(f"need r_max > r_min, got r_min={r_min}, r_max={r_max}")
        uv = self.median_waypoints(n).clamp(0.0, 1.0)
        r = self.half_widths(n, dt_resolution, radius)
        z = ((r - r_min) / (r_max - r_min)).clamp(0.0, 1.0)
        return torch.cat([uv, z.unsqueeze(-1)], dim=-1).float()
