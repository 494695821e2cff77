"""strokes.svg: the written strokes in millimetres on the writing area, one ``<path>`` per stroke per layer.

The SVG is the writing area (``width``/``height`` in mm, ``viewBox`` in mm: 0 0 60 60 for the 0.06 m
board), x right and y down as the camera sees it.  Two layers (Inkscape ``<g>`` layers, so a plotter
program can draw one alone):

* ``outline``: per stroke a filled path, the ink the simulated brush leaves along the trajectory,
  traced with OpenCV's contours on a grid of ``outline_px`` (holes as subpaths, ``fill-rule``
  evenodd).  Its ``id`` is ``<order>_<type>`` and ``data-type`` its type letter, as
  ``calligraphy.writing.svg`` reads a user's strokes: ``write.py strokes=strokes.svg`` writes it again.
* ``centre-line``: per stroke the brush centre as a polyline, ``fill="none"`` (so that reader skips
  it), ``stroke-width`` the brush's mean width along it, the range in ``data-width-mm``.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import cv2
import numpy as np
import torch

from calligraphy.config.export import SvgExport
from calligraphy.writing.animation import NO_INK
from calligraphy.writing.exports.source import BoardStroke, ExportSource, board_strokes
from envs.brush import render

__all__ = ["strokes_svg"]

SVG_NS, INKSCAPE_NS = "http://www.w3.org/2000/svg", "http://www.inkscape.org/namespaces/inkscape"
TRACE_TOLERANCE_PX = 0.5  # the traced outline keeps within half a grid pixel of the ink's edge (approxPolyDP)
SAME_POINT_MM = 1e-3  # centre-line points closer than this to the last one kept add nothing at 3 decimals
INK, CENTRE = "#000000", "#c00000"


def _mm(v: float) -> str:
    return f"{v:.3f}".rstrip("0").rstrip(".")


def _points(pts: np.ndarray) -> str:
    return " L ".join(f"{_mm(x)},{_mm(y)}" for x, y in pts)


def outline_paths(strokes: list[BoardStroke], written: ExportSource, grid: int) -> list[str]:
    """Per stroke, its ink's outline as path data in mm: the brush rendered along its samples at
    ``grid`` pixels across the writing area, binarised at 0.5 as the camera does, traced."""
    n = max(len(s.uvz) for s in strokes)
    paths = np.stack([np.concatenate([s.uvz, np.repeat(s.uvz[-1:], n - len(s.uvz), 0)]) for s in strokes])
    for i, s in enumerate(strokes):  # one batch, padded at the stroke's end by samples that leave no ink
        paths[i, len(s.uvz) :, 2] = NO_INK
    ink = render(torch.from_numpy(paths).float(), written.writer.brush, grid).numpy()
    out = []
    for mask, s in zip(ink >= 0.5, strokes):
        contours, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_CCOMP, cv2.CHAIN_APPROX_NONE)
        subpaths = []
        for c in contours:
            c = cv2.approxPolyDP(c, TRACE_TOLERANCE_PX, True)[:, 0].astype(np.float64)
            if len(c) >= 3:  # pixel (i, j) is the square [i, i + 1] of the grid: its centre is i + 0.5
                subpaths.append("M " + _points((c + 0.5) / grid * s.side_mm) + " Z")
        out.append(" ".join(subpaths))
    return out


def centre_line(s: BoardStroke) -> str:
    """The stroke's centre as path data in mm, repeated points dropped (a standing brush is one point)."""
    pts = s.xy_mm
    keep = [0]
    for i in range(1, len(pts)):
        if np.linalg.norm(pts[i] - pts[keep[-1]]) >= SAME_POINT_MM:
            keep.append(i)
    kept = pts[keep] if len(keep) > 1 else pts[[0, 0]]  # a dot: a zero-length line, drawn by its round caps
    return "M " + _points(kept)


def mean_width(s: BoardStroke, written: ExportSource) -> float:
    """The brush width along the stroke, averaged by length on the paper (the press in place adds none)."""
    width = s.width_mm(written.writer)
    seg = np.linalg.norm(np.diff(s.xy_mm, axis=0), axis=1)
    if seg.sum() <= 0:
        return float(width.mean())
    return float(((width[1:] + width[:-1]) / 2 * seg).sum() / seg.sum())


def stroke_id(s: BoardStroke) -> str:
    return f"{s.order:02d}" + (f"_{s.type}" if s.type is not None else "")


def strokes_svg(written: ExportSource, cfg: SvgExport) -> bytes:
    """strokes.svg's bytes (see the module's docstring)."""
    strokes = board_strokes(written)
    side = _mm(strokes[0].side_mm)
    ET.register_namespace("", SVG_NS)
    ET.register_namespace("inkscape", INKSCAPE_NS)
    svg = ET.Element(f"{{{SVG_NS}}}svg", {"width": f"{side}mm", "height": f"{side}mm", "viewBox": f"0 0 {side} {side}"})
    ET.SubElement(svg, f"{{{SVG_NS}}}title").text = written.name
    ET.SubElement(svg, f"{{{SVG_NS}}}desc").text = (
        f"{len(strokes)} strokes written by the simulated robot, in writing order; millimetres on the "
        f"{side} mm writing area, x right, y down (the top edge is the one away from the robot)"
    )
    if cfg.outline:
        layer = _layer(svg, "outline", {"fill": INK, "fill-rule": "evenodd", "stroke": "none"})
        for s, d in zip(strokes, outline_paths(strokes, written, cfg.outline_px)):
            attrib = {"id": stroke_id(s), "d": d} | ({"data-type": s.type} if s.type is not None else {})
            ET.SubElement(layer, f"{{{SVG_NS}}}path", attrib)
    if cfg.centre_line:
        style = {"fill": "none", "stroke": CENTRE, "stroke-linecap": "round", "stroke-linejoin": "round"}
        layer = _layer(svg, "centre-line", style)
        for s in strokes:
            width = s.width_mm(written.writer)
            attrib = {
                "id": f"centre-{stroke_id(s)}",
                "d": centre_line(s),
                "stroke-width": _mm(mean_width(s, written)),
                "data-width-mm": f"{_mm(width.min())} {_mm(width.max())}",
            }
            ET.SubElement(layer, f"{{{SVG_NS}}}path", attrib)
    ET.indent(svg)
    return ET.tostring(svg, encoding="utf-8", xml_declaration=True) + b"\n"


def _layer(svg: ET.Element, name: str, style: dict[str, str]) -> ET.Element:
    return ET.SubElement(
        svg,
        f"{{{SVG_NS}}}g",
        {"id": name, f"{{{INKSCAPE_NS}}}groupmode": "layer", f"{{{INKSCAPE_NS}}}label": name, **style},
    )
