"""Per-class train/test counts of a selection, without rasterising anything."""

from __future__ import annotations

from typing import Iterable

import numpy as np

from calligraphy.data.dataset import character_split, select_strokes
from calligraphy.data.records import DEFAULT_CLASSES, STROKE_TYPES, load_records, resolve_classes


def split_stats(
    classes: str | Iterable[str] = DEFAULT_CLASSES,
    max_per_class: int | None = 600,
    test_fraction: float = 0.2,
    seed: int = 0,
) -> dict:
    records = load_records()
    letters = resolve_classes(classes)
    idx, labels = select_strokes(records, letters, "all", max_per_class, test_fraction, seed)
    in_test = character_split(records, test_fraction, seed)[idx]
    rows = []
    for label, letter in enumerate(letters):
        mine = labels == label
        n_test = int((mine & in_test).sum())
        rows.append(
            {
                "letter": letter,
                "name": STROKE_TYPES[letter].name,
                "train": int(mine.sum()) - n_test,
                "test": n_test,
                "total": int(mine.sum()),
                "available": int((records.type_codes == ord(letter)).sum()),
            }
        )
    return {
        "seed": seed,
        "test_fraction": test_fraction,
        "max_per_class": max_per_class,
        "n_records": len(records),
        "n_characters": int(len(np.unique(records.char_codes))),
        "classes": rows,
        "train": sum(r["train"] for r in rows),
        "test": sum(r["test"] for r in rows),
        "total": sum(r["total"] for r in rows),
    }


def format_table(stats: dict) -> str:
    # the Chinese name goes last: CJK glyphs are two columns wide and would break the alignment
    lines = [f"{'class':<6}{'train':>7}{'test':>7}{'total':>7}{'avail':>8}  name"]
    for r in stats["classes"]:
        lines.append(f"{r['letter']:<6}{r['train']:>7}{r['test']:>7}{r['total']:>7}{r['available']:>8}  {r['name']}")
    lines.append(f"{'all':<6}{stats['train']:>7}{stats['test']:>7}{stats['total']:>7}")
    lines.append(
        f"seed {stats['seed']}, test fraction {stats['test_fraction']}, max per class {stats['max_per_class']}; "
        f"{stats['n_records']} strokes from {stats['n_characters']} characters in the data set"
    )
    return "\n".join(lines)
