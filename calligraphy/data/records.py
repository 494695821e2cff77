"""The committed stroke records and the stroke-type table, read from this package's files.

Nothing here reads ``../shared``: a clone of the project carries the data (see ``strokes/NOTICE.md``).
"""

from __future__ import annotations

import gzip
import io
import json
from dataclasses import dataclass
from functools import cached_property, lru_cache
from pathlib import Path
from types import MappingProxyType
from typing import Iterable, NamedTuple

import numpy as np

from calligraphy.data.build import ARRAY_NAMES, DATA_FILE, N_POINTS, decode_path

DATA_DIR = Path(__file__).resolve().parent / "strokes"

__all__ = [
    "DATA_DIR",
    "STROKE_TYPES",
    "DEFAULT_CLASSES",
    "StrokeType",
    "StrokeRecord",
    "StrokeRecords",
    "load_records",
    "resolve_classes",
]


class StrokeType(NamedTuple):
    letter: str
    name: str  # Chinese name as in cnchar, variants joined with "/" (e.g. 横撇/横钩)
    shape: str  # the CJK stroke glyph(s)
    kind: str  # cnchar's 平笔 (simple) or 折笔 (with turns)
    fold_count: int
    pinyin: str
    english: str


class StrokeRecord(NamedTuple):
    char: str
    stroke_index: int
    type: str  # stroke-type letter
    path: str  # SVG outline in the source's 1024 box (y up)
    median: np.ndarray  # (M, 2) float32 centre line, writing order, source coordinates


def _load_types() -> MappingProxyType:
    table = json.loads((DATA_DIR / "types.json").read_text(encoding="utf-8"))
    return MappingProxyType({k: StrokeType(letter=k, **table[k]) for k in sorted(table)})


# Ordered by letter, all of cnchar's types (cnchar defines 26 letters a-z, 'd' being 点2).
STROKE_TYPES: MappingProxyType = _load_types()

# The six strokes of the paper's Fig. 7: 横, 捺, 竖提, 撇, 横撇/横钩, 点.
DEFAULT_CLASSES: tuple[str, ...] = ("j", "l", "h", "s", "e", "k")


@dataclass(frozen=True, eq=False)
class StrokeRecords:
    """Column store of every stroke; ``records[i]`` gives one ``StrokeRecord``."""

    char_codes: np.ndarray  # (S,) uint32
    stroke_index: np.ndarray  # (S,) uint8
    type_codes: np.ndarray  # (S,) uint8 ASCII letter
    path_offsets: np.ndarray  # (S+1,) int32 into path_cmds
    path_cmds: np.ndarray  # (C,) uint8 ASCII command letter
    path_coords: np.ndarray  # (K, 2) int16, half font units
    median_offsets: np.ndarray  # (S+1,) int32 into median_points
    median_points: np.ndarray  # (P, 2) int16, font units

    def __len__(self) -> int:
        return len(self.char_codes)

    @cached_property
    def coord_offsets(self) -> np.ndarray:
        """(C+1,) start of each command's control points in ``path_coords``."""
        per_cmd = np.zeros(256, np.int64)
        for cmd, n in N_POINTS.items():
            per_cmd[ord(cmd)] = n
        return np.concatenate([[0], np.cumsum(per_cmd[self.path_cmds])])

    @cached_property
    def chars(self) -> list[str]:
        return [chr(c) for c in self.char_codes.tolist()]

    @cached_property
    def types(self) -> np.ndarray:
        """(S,) array of one-letter strings."""
        return self.type_codes.view("S1").astype(str)

    def counts(self) -> dict[str, int]:
        found = np.bincount(self.type_codes, minlength=256)
        return {k: int(found[ord(k)]) for k in STROKE_TYPES}

    def path(self, i: int) -> str:
        c0, c1 = self.path_offsets[i], self.path_offsets[i + 1]
        k0, k1 = self.coord_offsets[c0], self.coord_offsets[c1]
        return decode_path(self.path_cmds[c0:c1], self.path_coords[k0:k1])

    def median(self, i: int) -> np.ndarray:
        return self.median_points[self.median_offsets[i] : self.median_offsets[i + 1]].astype(np.float32)

    def __getitem__(self, i: int) -> StrokeRecord:
        i = int(i)
        if not -len(self) <= i < len(self):
            raise IndexError(f"stroke record {i} out of range (0..{len(self) - 1})")
        i %= len(self)
        return StrokeRecord(
            self.chars[i], int(self.stroke_index[i]), chr(self.type_codes[i]), self.path(i), self.median(i)
        )


@lru_cache(maxsize=1)
def load_records() -> StrokeRecords:
    """All stroke records (72,547 from 6,807 characters), read once per process."""
    meta = json.loads((DATA_DIR / "meta.json").read_text(encoding="utf-8"))
    names = [a["name"] for a in meta["arrays"]]
    if tuple(names) != ARRAY_NAMES:
        raise ValueError(f"{DATA_DIR / 'meta.json'} lists arrays {names}, expected {list(ARRAY_NAMES)}")
    with gzip.open(DATA_DIR / DATA_FILE, "rb") as gz:
        stream = io.BytesIO(gz.read())
    arrays = {name: np.load(stream, allow_pickle=False) for name in names}
    return StrokeRecords(
        char_codes=arrays["char"],
        stroke_index=arrays["stroke_index"],
        type_codes=arrays["type"],
        path_offsets=arrays["path_offsets"],
        path_cmds=arrays["path_cmds"],
        path_coords=arrays["path_coords"],
        median_offsets=arrays["median_offsets"],
        median_points=arrays["median_points"],
    )


@lru_cache(maxsize=1)
def _aliases() -> dict[str, str]:
    """Every accepted spelling of a class -> its letter: the letter, the full Chinese name, and each
    variant of a two-variant name (横撇/横钩 answers to 横撇, 横钩 and cnchar's 横撇|横钩)."""
    out: dict[str, str] = {}
    for letter, info in STROKE_TYPES.items():
        out[letter] = letter
        out[info.name] = letter
        out[info.name.replace("/", "|")] = letter
        for part in info.name.split("/"):
            out.setdefault(part, letter)
    return out


def resolve_classes(classes: str | Iterable[str]) -> tuple[str, ...]:
    """Letters, Chinese names, a comma-separated string of them, or "all" -> tuple of letters."""
    if isinstance(classes, str):
        if classes.strip().lower() == "all":
            return tuple(STROKE_TYPES)
        classes = [c for c in classes.split(",") if c.strip()]
    items = [str(c).strip() for c in classes]
    if not items:
        raise ValueError("no stroke classes given")
    if len(items) == 1 and items[0].lower() == "all":
        return tuple(STROKE_TYPES)
    aliases = _aliases()
    letters = []
    for item in items:
        if item not in aliases:
            valid = ", ".join(f"{k} ({v.name})" for k, v in STROKE_TYPES.items())
            raise ValueError(f"unknown stroke class {item!r}; valid classes: {valid}, or 'all'")
        letters.append(aliases[item])
    dupes = sorted({c for c in letters if letters.count(c) > 1})
    if dupes:
        raise ValueError(f"stroke classes given more than once: {dupes}")
    return tuple(letters)
