"""The stroke data set (design.md section 2): labelled stroke outlines and medians from
hanzi-writer-data + cnchar-order, rasterised to training images, with oracle waypoints."""

from calligraphy.data.dataset import SPLITS, StrokeDataset, character_split, select_strokes
from calligraphy.data.folder import ImageFolderStrokes, load_image_folder
from calligraphy.data.raster import NORMALISATIONS
from calligraphy.data.records import (
    DATA_DIR,
    DEFAULT_CLASSES,
    STROKE_TYPES,
    StrokeRecord,
    StrokeRecords,
    StrokeType,
    load_records,
    resolve_classes,
)

__all__ = [
    "DATA_DIR",
    "DEFAULT_CLASSES",
    "NORMALISATIONS",
    "SPLITS",
    "STROKE_TYPES",
    "ImageFolderStrokes",
    "StrokeDataset",
    "StrokeRecord",
    "StrokeRecords",
    "StrokeType",
    "character_split",
    "load_image_folder",
    "load_records",
    "resolve_classes",
    "select_strokes",
]
