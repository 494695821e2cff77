"""The strokes of a character, in writing order: from the built-in data, or from a user's folder.

Either source gives, per stroke, its type letter and, in the character box frame (the whole
writing area is the character's box, u right, v down), its reference image; in the crop frame
(the stroke's bounding box fills the image, as the actor is trained) its image and the similarity
that maps the character box to it.  The built-in data also gives the oracle waypoints (the
median, with the press from the outline's width).

A user's folder holds one image per stroke, all of the same character box, named by order with the
stroke type after an underscore: ``01_k.png``, ``02_j.png``, ... (a letter of cnchar's table,
``python -m calligraphy.data stats --classes all``, or its Chinese name: ``02_横.png``); the number
fixes the order.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from .data import StrokeDataset, load_records, resolve_classes
from .data.folder import IMAGE_SUFFIXES

__all__ = ["CharacterError", "DataStrokes", "FolderStrokes", "character_strokes", "folder_strokes", "to_char_box"]

FOLDER_NAME = re.compile(r"^(\d+)_(.+)$")
FOLDER_HINT = "one image per stroke, named by order and type: 01_k.png, 02_j.png, ... (or 01_点.png, 02_横.png)"


class CharacterError(ValueError):
    """A character or a stroke folder that cannot be written (not in the data, bad file...)."""


def to_char_box(waypoints: torch.Tensor, transforms: torch.Tensor) -> torch.Tensor:
    """(K, N, 2+) crop-frame points -> the character box: u = (u' - du) / scale (the same for v).

    ``transforms`` (K, 3) holds (scale, du, dv) with crop = scale * char box + (du, dv); a third
    coordinate (the press) is returned unchanged (its width is re-solved by the caller)."""
    s, d = transforms[:, None, :1], transforms[:, None, 1:3]
    uv = (waypoints[..., :2] - d) / s
    return torch.cat([uv, waypoints[..., 2:]], dim=-1)


@dataclass
class DataStrokes:
    """Strokes of the built-in data set, given by record index (in writing order)."""

    record_indices: np.ndarray

    @property
    def types(self) -> list[str]:
        return load_records().types[self.record_indices].tolist()

    @property
    def chars(self) -> list[str]:
        recs = load_records()
        return [recs.chars[i] for i in self.record_indices.tolist()]

    @property
    def order(self) -> list[int]:
        return load_records().stroke_index[self.record_indices].astype(int).tolist()

    has_oracle = True

    def _ds(self, resolution: int, normalisation: str, margin: float = 0.125) -> StrokeDataset:
        return StrokeDataset(classes="all", resolution=resolution, normalisation=normalisation, margin=margin,
                             record_indices=self.record_indices)

    def reference(self, resolution: int) -> torch.Tensor:
        """(K, R, R) each stroke's outline in the character box, {0, 1}."""
        return self._ds(resolution, "char_box").images[:, 0]

    def crop(self, resolution: int, margin: float = 0.125) -> tuple[torch.Tensor, torch.Tensor]:
        """((K, 1, r, r) crop-frame images, (K, 3) transforms (scale, du, dv))."""
        ds = self._ds(resolution, "crop", margin)
        return ds.images, torch.tensor(ds.transforms, dtype=torch.float64)

    def oracle(self, n: int, r_min: float, r_max: float) -> torch.Tensor:
        """(K, n, 3) oracle waypoints in the character box, press through this width law."""
        return self._ds(32, "char_box").oracle_waypoints(n, r_min=r_min, r_max=r_max)


def _square(gray: np.ndarray, paper: int) -> np.ndarray:
    h, w = gray.shape
    side = max(h, w)
    out = np.full((side, side), paper, np.uint8)
    out[(side - h) // 2 : (side - h) // 2 + h, (side - w) // 2 : (side - w) // 2 + w] = gray
    return out


@dataclass
class FolderStrokes:
    """A user's strokes of one character: ``ink`` (K, S, S) {0, 1} masks of one square character box."""

    folder: Path
    files: list[Path]
    types: list[str]
    ink: np.ndarray
    has_oracle = False

    @property
    def chars(self) -> list[str]:
        return [self.folder.name] * len(self.types)

    @property
    def order(self) -> list[int]:
        return list(range(len(self.types)))

    def reference(self, resolution: int) -> torch.Tensor:
        from envs.preprocess import resize_binary

        return torch.from_numpy(np.stack([resize_binary(m, resolution) for m in self.ink]))

    def crop(self, resolution: int, margin: float = 0.125) -> tuple[torch.Tensor, torch.Tensor]:
        """As ``envs.preprocess.fit_to_square`` crops (the data set's crop, in pixels), with the transform."""
        from envs.preprocess import fit_to_square, resize_binary

        size = self.ink.shape[-1]
        images, transforms = [], []
        for m in self.ink:
            ys, xs = np.nonzero(m)
            h, w = ys.max() - ys.min() + 1, xs.max() - xs.min() + 1
            side = int(np.ceil(max(h, w) / (1.0 - 2.0 * margin)))
            # crop pixel = box pixel - (x0, y0) + ((side - w) // 2, (side - h) // 2), over a side-pixel canvas
            transforms.append((size / side, ((side - w) // 2 - xs.min()) / side, ((side - h) // 2 - ys.min()) / side))
            images.append(resize_binary(fit_to_square(m, margin), resolution))
        return torch.from_numpy(np.stack(images))[:, None], torch.tensor(transforms, dtype=torch.float64)

    def oracle(self, n: int, r_min: float, r_max: float) -> torch.Tensor:
        raise CharacterError(f"the strokes of {self.folder} come with no medians, so there are no oracle waypoints: "
                             "write them with method=policy")


def character_strokes(char: str) -> DataStrokes:
    """The built-in data's strokes of one character, in stroke order."""
    if not isinstance(char, str) or len(char) != 1:
        raise CharacterError(f"character must be one character, got {char!r} (several: text=...)")
    recs = load_records()
    idx = np.nonzero(recs.char_codes == ord(char))[0]
    if not len(idx):
        raise CharacterError(
            f"the character {char} (U+{ord(char):04X}) is not in the built-in data ({len(np.unique(recs.char_codes))} characters); "
            f"write it from a folder of its strokes instead: strokes=<folder>, {FOLDER_HINT}"
        )
    return DataStrokes(idx[np.argsort(recs.stroke_index[idx], kind="stable")])


def folder_strokes(folder: str | Path, invert="auto") -> FolderStrokes:
    """A user's folder of one character's strokes (see the module's docstring); every file is checked."""
    from envs.preprocess import binarize

    from .write import WriteError, detect_ink_is_dark, read_stroke_image

    folder = Path(folder)
    if not folder.is_dir():
        raise CharacterError(f"strokes: {folder} is not a folder ({FOLDER_HINT})")
    files = sorted(p for p in folder.iterdir() if p.is_file() and not p.name.startswith("."))
    if not files:
        raise CharacterError(f"strokes: the folder {folder} is empty ({FOLDER_HINT})")
    numbered = []
    for p in files:
        m = FOLDER_NAME.match(p.stem)
        if p.suffix.lower() not in IMAGE_SUFFIXES or not m:
            raise CharacterError(f"strokes: {p.name} in {folder} is not named <order>_<type>.<image suffix> ({FOLDER_HINT})")
        try:
            letters = resolve_classes([m.group(2)])
        except ValueError as e:
            raise CharacterError(f"strokes: {p.name}: {e}") from None
        if len(letters) != 1:
            raise CharacterError(f"strokes: {p.name}: one stroke type per file, not {m.group(2)!r}")
        (letter,) = letters
        numbered.append((int(m.group(1)), letter, p))
    orders = [n for n, _, _ in numbered]
    if len(set(orders)) != len(orders):
        raise CharacterError(f"strokes: two files of {folder} have the same order number {sorted(n for n in orders if orders.count(n) > 1)[0]}")
    numbered.sort()
    masks, shape = [], None
    for _, _, p in numbered:
        try:
            gray = read_stroke_image(p)
        except WriteError as e:
            raise CharacterError(f"strokes: {e}") from None
        if shape is not None and gray.shape != shape:
            raise CharacterError(f"strokes: {p.name} is {gray.shape[1]}x{gray.shape[0]} px, the others {shape[1]}x{shape[0]}: "
                                 "every stroke image must show the same character box")
        shape = gray.shape
        if int(gray.max()) == int(gray.min()):
            raise CharacterError(f"strokes: {p} is one flat grey level: no stroke in it (empty image)")
        dark = detect_ink_is_dark(gray) if invert == "auto" else not invert
        ink = binarize(_square(gray, 255 if dark else 0), ink_is_dark=dark)
        if not ink.any() or ink.all():
            raise CharacterError(f"strokes: {p} holds no stroke after binarisation (empty image)")
        masks.append(ink)
    return FolderStrokes(folder, [p for _, _, p in numbered], [t for _, t, _ in numbered], np.stack(masks))
