"""A folder of the user's own stroke images (e.g. textbook scans), one sub-folder per class.

Each image goes through the camera's preprocessing (``envs.preprocess.preprocess_image``:
binarise, crop to the ink, resize), so scans meet the networks in the same form as the robot's
writing and the built-in data set.
"""

from __future__ import annotations

from pathlib import Path
from typing import Iterable

import cv2
import numpy as np
import torch

from calligraphy.config.schema import CROP_MARGIN
from calligraphy.core.image_file import IMAGE_SUFFIXES, check_image_size
from calligraphy.data.records import STROKE_TYPES, resolve_classes
from envs.preprocess import preprocess_image

__all__ = ["IMAGE_SUFFIXES", "PREPROCESS_NORMALISATION", "ImageFolderStrokes", "load_image_folder"]

# The data set's names for the frame -> preprocess_image's: a user image has no character box,
# so char_box keeps the image's own frame.
PREPROCESS_NORMALISATION = {"crop": "crop", "char_box": "none", "none": "none"}


def _visible(path: Path) -> bool:
    return not path.name.startswith(".")


class ImageFolderStrokes(torch.utils.data.Dataset):
    """``images`` (N, 1, R, R) float32 in {0, 1}, ``labels`` (N,) long indexing ``classes``,
    ``paths`` the image files, in class order then file-name order; ``skipped`` the files that are
    not images by their suffix (a readme beside the scans)."""

    def __init__(
        self,
        root: str | Path,
        classes: str | Iterable[str] | None = None,
        resolution: int = 32,
        normalisation: str = "crop",
        margin: float = CROP_MARGIN,
    ):
        if normalisation not in PREPROCESS_NORMALISATION:
            raise ValueError(f"unknown normalisation {normalisation!r}; expected 'crop' or 'char_box'")
        root = Path(root)
        by_letter = class_folders(root)
        if classes is None:
            self.classes = tuple(k for k in STROKE_TYPES if k in by_letter)
        else:
            self.classes = resolve_classes(classes)
            missing = [c for c in self.classes if c not in by_letter]
            if missing:
                raise ValueError(f"image folder {root} has no sub-folder for classes {missing}")
        self.class_names = tuple(STROKE_TYPES[c].name for c in self.classes)
        self.root, self.resolution, self.normalisation, self.margin = root, int(resolution), normalisation, margin

        images, labels, paths = [], [], []
        self.skipped: list[Path] = []  # files of other types in the class folders
        for label, letter in enumerate(self.classes):
            files, others = image_files(by_letter[letter])
            self.skipped += others
            for path in files:
                images.append(read_image(path, self.resolution, normalisation, margin))
                labels.append(label)
                paths.append(path)
        self.images = torch.from_numpy(np.stack(images)).unsqueeze(1)
        self.labels = torch.tensor(labels, dtype=torch.long)
        self.paths = paths

    def __len__(self) -> int:
        return len(self.paths)

    def __getitem__(self, i: int) -> tuple[torch.Tensor, torch.Tensor]:
        return self.images[i], self.labels[i]

    def counts(self) -> dict[str, int]:
        found = np.bincount(self.labels.numpy(), minlength=len(self.classes))
        return {c: int(n) for c, n in zip(self.classes, found)}


def class_folders(root: Path) -> dict[str, Path]:
    """Class letter -> its sub-folder of ``root``, each named by a letter or Chinese name of cnchar's table."""
    if not root.exists():
        raise FileNotFoundError(f"image folder not found: {root}")
    if not root.is_dir():
        raise NotADirectoryError(f"not a folder: {root}")
    folders = sorted(p for p in root.iterdir() if p.is_dir() and _visible(p))
    if not folders:
        raise ValueError(
            f"image folder {root} has no class sub-folders (one per stroke class, named by "
            f"letter or Chinese name, e.g. {root / 'j'} or {root / '横'})"
        )
    by_letter: dict[str, Path] = {}
    for folder in folders:
        try:
            (letter,) = resolve_classes([folder.name])
        except ValueError as err:
            raise ValueError(f"unknown class sub-folder {folder}: {err}") from None
        if letter in by_letter:
            raise ValueError(f"sub-folders {by_letter[letter]} and {folder} name the same class {letter!r}")
        by_letter[letter] = folder
    return by_letter


def image_files(folder: Path) -> tuple[list[Path], list[Path]]:
    """(the class folder's images, its other files) in file-name order: a stray readme.txt or notes
    file beside the scans is not an image, so it is skipped and listed."""
    found = sorted(p for p in folder.iterdir() if p.is_file() and _visible(p))
    files = [p for p in found if p.suffix.lower() in IMAGE_SUFFIXES]
    if not files:
        raise ValueError(f"class folder {folder} holds no images ({', '.join(IMAGE_SUFFIXES)})")
    return files, [p for p in found if p.suffix.lower() not in IMAGE_SUFFIXES]


def read_image(path: Path, resolution: int, normalisation: str, margin: float) -> np.ndarray:
    """One image file through the camera's preprocessing: (R, R) float32 in {0, 1}."""
    check_image_size(path)  # from its header, before anything decodes it: a small file may promise gigabytes
    gray = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    if gray is None or gray.size == 0:
        raise ValueError(f"not a readable image: {path} (expected one of {', '.join(IMAGE_SUFFIXES)})")
    try:
        img = preprocess_image(
            gray, size=resolution, normalisation=PREPROCESS_NORMALISATION[normalisation], margin=margin
        )
    except ValueError as err:
        raise ValueError(f"{path}: {err}") from None
    return np.asarray(img, np.float32)


def load_image_folder(
    path: str | Path,
    classes: str | Iterable[str] | None = None,
    resolution: int = 32,
    normalisation: str = "crop",
    margin: float = CROP_MARGIN,
) -> ImageFolderStrokes:
    return ImageFolderStrokes(path, classes=classes, resolution=resolution, normalisation=normalisation, margin=margin)
