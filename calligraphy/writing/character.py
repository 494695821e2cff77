"""The strokes of a character, in writing order: from the built-in data, or a user's folder or SVG file.

Either source gives, per stroke, its type letter and, in the character box frame (the whole
writing area is the character's box, u right, v down), its reference image; in the crop frame
(the stroke's bounding box fills the image, as the actor is trained) its image and the similarity
that maps the character box to it.  The built-in data also gives the oracle waypoints (the
median, with the press from the outline's width).

A user's folder holds one image per stroke, all of the same character box, named by order with the
stroke type after an underscore: ``01_k.png``, ``02_j.png``, ... (a letter of cnchar's table,
``python -m calligraphy.data stats --classes all``, or its Chinese name: ``02_横.png``); the number
fixes the order.

A user's SVG file holds one ``<path>`` per stroke, in writing order (document order), its outline
in the character box (the root's ``viewBox``; ``calligraphy.writing.svg`` reads it): a font glyph split into
strokes, or a hanzi-writer style file.  Each path gives its type by a ``data-type`` attribute
(``data-type="k"`` or ``"横"``) or by an ``id`` named as the folder's files are (``id="01_k"``);
where every id carries an order number, the numbers fix the order.  Each stroke's mask is the
outline rasterised into a 256 px square box (``calligraphy.writing.svg.SVG_RESOLUTION``); its reference
and crop images are rasterised from the outline itself at the resolution asked, as the data's are.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from calligraphy.config.schema import CROP_MARGIN
from calligraphy.core.image_file import IMAGE_SUFFIXES
from calligraphy.data import StrokeDataset, load_records, resolve_classes
from calligraphy.data.dataset import SUPERSAMPLE
from calligraphy.data.raster import normalising_transform, rasterise
from calligraphy.writing.errors import WriteError
from calligraphy.writing.image_input import detect_ink_is_dark, read_stroke_image
from calligraphy.writing.svg import SVG_RESOLUTION, SvgError, rasterise_path, read_svg
from envs.preprocess import binarize, fit_to_square, resize_binary

__all__ = [
    "CharacterError",
    "DataStrokes",
    "FolderStrokes",
    "SvgStrokes",
    "character_strokes",
    "folder_strokes",
    "svg_strokes",
    "to_char_box",
    "user_strokes",
]

FOLDER_NAME = re.compile(r"^(\d+)_(.+)$")
FOLDER_HINT = "one image per stroke, named by order and type: 01_k.png, 02_j.png, ... (or 01_点.png, 02_横.png)"
SVG_HINT = (
    'an .svg file with one <path> per stroke in writing order, each typed by data-type="k" (or "横") '
    'or by an id named by order and type: id="01_k"'
)


class CharacterError(ValueError):
    """A character, a stroke folder or an SVG file that cannot be written (not in the data, bad file...)."""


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

    def _ds(self, resolution: int, normalisation: str, margin: float = CROP_MARGIN) -> StrokeDataset:
        return StrokeDataset(
            classes="all",
            resolution=resolution,
            normalisation=normalisation,
            margin=margin,
            record_indices=self.record_indices,
        )

    def reference(self, resolution: int) -> torch.Tensor:
        """(K, R, R) each stroke's outline in the character box, {0, 1}."""
        return self._ds(resolution, "char_box").images[:, 0]

    def crop(self, resolution: int, margin: float = CROP_MARGIN) -> tuple[torch.Tensor, torch.Tensor]:
        """((K, 1, r, r) crop-frame images, (K, 3) transforms (scale, du, dv))."""
        ds = self._ds(resolution, "crop", margin)
        return ds.images, torch.tensor(ds.transforms, dtype=torch.float64)

    def oracle(self, n: int, r_min: float, r_max: float) -> torch.Tensor:
        """(K, n, 3) oracle waypoints in the character box, press through this width law."""
        return self._ds(32, "char_box").oracle_waypoints(n, r_min=r_min, r_max=r_max)

    def medians(self) -> list[np.ndarray]:
        """Per stroke its median, (M, 2) float32 (u, v) in the character box [0, 1]."""
        return self._ds(32, "char_box").medians


def _square(gray: np.ndarray, paper: int) -> np.ndarray:
    h, w = gray.shape
    side = max(h, w)
    out = np.full((side, side), paper, np.uint8)
    out[(side - h) // 2 : (side - h) // 2 + h, (side - w) // 2 : (side - w) // 2 + w] = gray
    return out


@dataclass
class FolderStrokes:
    """A user's strokes of one character: ``ink`` (K, S, S) {0, 1} masks of one square character box.

    ``folder`` is the folder of stroke images or the SVG file; ``files`` per stroke its image, or
    for an SVG file ``<file>#<n>`` with n the path's place among the file's ``<path>`` elements."""

    folder: Path
    files: list[Path]
    types: list[str]
    ink: np.ndarray
    has_oracle = False

    @property
    def name(self) -> str:
        """The character's name: the folder's, or the SVG file's without its suffix."""
        return self.folder.stem if self.folder.suffix.lower() == ".svg" else self.folder.name

    @property
    def chars(self) -> list[str]:
        return [self.name] * len(self.types)

    @property
    def order(self) -> list[int]:
        return list(range(len(self.types)))

    def reference(self, resolution: int) -> torch.Tensor:
        return torch.from_numpy(np.stack([resize_binary(m, resolution) for m in self.ink]))

    def crop(self, resolution: int, margin: float = CROP_MARGIN) -> tuple[torch.Tensor, torch.Tensor]:
        """As ``envs.preprocess.fit_to_square`` crops (the data set's crop, in pixels), with the transform."""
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
        raise CharacterError(
            f"the strokes of {self.folder} come with no medians, so there are no oracle waypoints: "
            "write them with method=policy (a run's actor) or method=fit"
        )


@dataclass
class SvgStrokes(FolderStrokes):
    """A user's SVG file of one character: as a folder's strokes, with the outlines themselves
    (``polys``, per stroke its polygons in the character box), so that the reference and the crop
    are rasterised from the outline at the resolution asked, as the built-in data's are."""

    polys: list[list[np.ndarray]] = None

    def reference(self, resolution: int) -> torch.Tensor:
        return torch.from_numpy(np.stack([rasterise(p, resolution, SUPERSAMPLE) for p in self.polys]))

    def crop(self, resolution: int, margin: float = CROP_MARGIN) -> tuple[torch.Tensor, torch.Tensor]:
        """The data set's crop normalisation of the outline (``normalising_transform``), with the transform."""
        transforms = [normalising_transform(p, "crop", margin) for p in self.polys]
        images = [
            rasterise([q * sc + (du, dv) for q in p], resolution, SUPERSAMPLE)
            for p, (sc, du, dv) in zip(self.polys, transforms)
        ]
        return torch.from_numpy(np.stack(images))[:, None], torch.tensor(transforms, dtype=torch.float64)


def character_strokes(char: str) -> DataStrokes:
    """The built-in data's strokes of one character, in stroke order."""
    if not isinstance(char, str) or len(char) != 1:
        raise CharacterError(f"character must be one character, got {char!r} (several: text=...)")
    recs = load_records()
    idx = np.nonzero(recs.char_codes == ord(char))[0]
    if not len(idx):
        raise CharacterError(
            f"the character {char} (U+{ord(char):04X}) is not in the built-in data ({len(np.unique(recs.char_codes))} characters); "
            f"write it from a folder of its strokes instead: strokes=<folder>, {FOLDER_HINT}; or strokes=<file>.svg, {SVG_HINT}"
        )
    return DataStrokes(idx[np.argsort(recs.stroke_index[idx], kind="stable")])


def _stroke_letter(name: str, where: str, per: str) -> str:
    """The one cnchar letter that a stroke's given type (a letter or a Chinese name) names; ``where``
    says which file or path gave it, ``per`` what holds one stroke ("file", "path")."""
    try:
        letters = resolve_classes([name])
    except ValueError as e:
        raise CharacterError(f"strokes: {where}: {e}") from None
    if len(letters) != 1:
        raise CharacterError(f"strokes: {where}: one stroke type per {per}, not {name!r}")
    return letters[0]


def _repeated(orders: list[int]) -> int | None:
    """The smallest order number given to two strokes, or None."""
    twice = sorted(n for n in orders if orders.count(n) > 1)
    return twice[0] if twice else None


def folder_strokes(folder: str | Path, invert="auto") -> FolderStrokes:
    """A user's folder of one character's strokes (see the module's docstring); every file is checked."""
    folder = Path(folder)
    if not folder.is_dir():
        raise CharacterError(f"strokes: {folder} is not a folder ({FOLDER_HINT}) nor an .svg file ({SVG_HINT})")
    files = sorted(p for p in folder.iterdir() if p.is_file() and not p.name.startswith("."))
    if not files:
        raise CharacterError(f"strokes: the folder {folder} is empty ({FOLDER_HINT})")
    numbered = []
    for p in files:
        m = FOLDER_NAME.match(p.stem)
        if p.suffix.lower() not in IMAGE_SUFFIXES or not m:
            raise CharacterError(
                f"strokes: {p.name} in {folder} is not named <order>_<type>.<image suffix> ({FOLDER_HINT})"
            )
        numbered.append((int(m.group(1)), _stroke_letter(m.group(2), p.name, "file"), p))
    twice = _repeated([n for n, _, _ in numbered])
    if twice is not None:
        raise CharacterError(f"strokes: two files of {folder} have the same order number {twice}")
    numbered.sort()
    masks, shape = [], None
    for _, _, p in numbered:
        try:
            gray = read_stroke_image(p)
        except WriteError as e:
            raise CharacterError(f"strokes: {e}") from None
        if shape is not None and gray.shape != shape:
            raise CharacterError(
                f"strokes: {p.name} is {gray.shape[1]}x{gray.shape[0]} px, the others {shape[1]}x{shape[0]}: "
                "every stroke image must show the same character box"
            )
        shape = gray.shape
        if int(gray.max()) == int(gray.min()):
            raise CharacterError(f"strokes: {p} is one flat grey level: no stroke in it (empty image)")
        dark = detect_ink_is_dark(gray) if invert == "auto" else not invert
        ink = binarize(_square(gray, 255 if dark else 0), ink_is_dark=dark)
        if not ink.any() or ink.all():
            raise CharacterError(f"strokes: {p} holds no stroke after binarisation (empty image)")
        masks.append(ink)
    return FolderStrokes(folder, [p for _, _, p in numbered], [t for _, t, _ in numbered], np.stack(masks))


def _stroke_type(path, file: Path) -> tuple[int | None, str]:
    """(order number from the id or None, type letter) of one SVG path."""
    given = path.attrib.get("data-type")
    m = FOLDER_NAME.match(path.id or "")
    order = int(m.group(1)) if m else None
    name = given if given is not None else (m.group(2) if m else None)
    if name is None:
        raise CharacterError(
            f'strokes: {file.name}: {path.label} has no stroke type: give it data-type="k" (a letter of '
            'cnchar\'s table, python -m calligraphy.data stats --classes all, or its Chinese name: data-type="横") '
            'or an id named by order and type: id="01_k"'
        )
    how = "data-type" if given is not None else "id"
    return order, _stroke_letter(name, f"{file.name}: {path.label}, its {how}", "path")


def svg_strokes(file: str | Path) -> SvgStrokes:
    """A user's SVG file of one character's strokes, one ``<path>`` per stroke (see the module's docstring)."""
    file = Path(file)
    if not file.is_file():
        raise CharacterError(
            f"strokes: {file} " + ("is not a file" if file.exists() else "does not exist") + f" ({SVG_HINT})"
        )
    try:
        paths = read_svg(file)
    except SvgError as e:
        raise CharacterError(f"strokes: {e}") from None
    typed = [(*_stroke_type(p, file), p) for p in paths]
    numbered = [t for t in typed if t[0] is not None]
    if numbered and len(numbered) != len(typed):
        bare = next(p for n, _, p in typed if n is None)
        raise CharacterError(
            f"strokes: {file.name}: some paths carry an order number in their id ({numbered[0][2].label}) and "
            f'others do not ({bare.label}): number every path (id="01_k", ...) or none (document order)'
        )
    if numbered:
        twice = _repeated([n for n, _, _ in typed])
        if twice is not None:
            raise CharacterError(f"strokes: two paths of {file.name} have the same order number {twice}")
        typed.sort(key=lambda t: t[0])
    masks = []
    for _, _, p in typed:
        mask = rasterise_path(p, SVG_RESOLUTION)
        if not mask.any():
            raise CharacterError(
                f"strokes: {file.name}: {p.label} covers no pixel of the {SVG_RESOLUTION} px character box "
                "(an empty outline, or one outside the viewBox)"
            )
        masks.append(mask)
    return SvgStrokes(
        file,
        [Path(f"{file}#{p.index}") for _, _, p in typed],
        [t for _, t, _ in typed],
        np.stack(masks),
        [p.polys for _, _, p in typed],
    )


def user_strokes(path: str | Path, invert="auto") -> FolderStrokes:
    """A user's strokes of one character: an ``.svg`` file (``svg_strokes``; ``invert`` does not
    apply to outlines) or a folder of stroke images (``folder_strokes``)."""
    if Path(path).suffix.lower() == ".svg":
        return svg_strokes(path)
    return folder_strokes(path, invert)
