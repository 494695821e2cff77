"""Read an SVG file's ``<path>`` outlines as polygons in the character box.

``read_svg(file)`` gives, per ``<path>`` in document order, its attributes and its outline
flattened to polygons in the (u, v) frame of the character box (u right, v down, both in [0, 1]):
the root's ``viewBox`` (or, without one, its ``width`` and ``height`` in px) is the box; a box that
is not square is fitted into a square one, centred, as a stroke image is.  The ``transform``
attributes of the path and of every element above it are composed (``matrix``, ``translate``,
``scale``, ``rotate``, ``skewX``, ``skewY``).  Path data may use M L H V Q T C S Z, absolute and
relative, with implicit repeated coordinates; curves are sampled at ``CURVE_SAMPLES`` points per
segment, as the data set's outlines are.  Arcs (A) are refused: glyph outlines do not use them.

Not strokes, so not read: paths inside elements that are never drawn (``defs``, ``clipPath``,
``mask``, ``symbol``, ``marker``, ``pattern``) and paths drawn with ``fill="none"`` (centre lines,
guides).
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from calligraphy.data.raster import CURVE_SAMPLES, rasterise

__all__ = ["SVG_RESOLUTION", "SvgError", "SvgPath", "read_svg", "rasterise_path"]

SVG_NS = "{http://www.w3.org/2000/svg}"
SVG_RESOLUTION = 256  # side in pixels of each stroke's mask of the character box
NOT_DRAWN = {"defs", "clipPath", "mask", "symbol", "marker", "pattern"}

_TOKEN = re.compile(r"\s*,?\s*(?:([MmLlHhVvQqTtCcSsZzAa])|([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?))")
_TRANSFORM = re.compile(r"\s*,?\s*([A-Za-z]+)\s*\(([^)]*)\)")
_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")
_LENGTH = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(px)?\s*$")
_ARGS = {"M": 2, "L": 2, "H": 1, "V": 1, "Q": 4, "T": 2, "C": 6, "S": 4, "Z": 0, "A": 7}


class SvgError(ValueError):
    """An SVG file that cannot be read as stroke outlines."""


@dataclass
class SvgPath:
    """One ``<path>`` of the file: its place among the file's ``<path>`` elements in document order
    (from 1), its attributes, and its outline as polygons (one per subpath, each (n, 2), n >= 3) in the character box."""

    index: int
    attrib: dict[str, str]
    polys: list[np.ndarray]

    @property
    def id(self) -> str | None:
        return self.attrib.get("id")

    @property
    def label(self) -> str:
        return f"path {self.index}" + (f" (id {self.id!r})" if self.id is not None else " (no id)")


def _local(tag) -> str | None:
    """An element's name in the SVG namespace (or with none), else None (comments, other namespaces)."""
    if not isinstance(tag, str):
        return None
    if tag.startswith(SVG_NS):
        return tag[len(SVG_NS) :]
    return None if tag.startswith("{") else tag


def _numbers(text: str) -> list[float]:
    return [float(x) for x in _NUMBER.findall(text)]


def parse_transform(text: str) -> np.ndarray:
    """A ``transform`` attribute -> the 3x3 matrix it applies (its rightmost item first, as SVG does)."""
    out, pos = np.eye(3), 0
    text = text.strip()
    while pos < len(text):
        m = _TRANSFORM.match(text, pos)
        if m is None:
            if not text[pos:].strip(" \t\n\r,"):
                break
            raise SvgError(f"transform {text!r}: cannot read {text[pos : pos + 20]!r}")
        name, args = m.group(1), _numbers(m.group(2))
        pos = m.end()
        n = len(args)
        if name == "matrix" and n == 6:
            a, b, c, d, e, f = args
            t = np.array([[a, c, e], [b, d, f], [0, 0, 1]], float)
        elif name == "translate" and n in (1, 2):
            t = np.array([[1, 0, args[0]], [0, 1, args[1] if n == 2 else 0.0], [0, 0, 1]], float)
        elif name == "scale" and n in (1, 2):
            t = np.diag([args[0], args[1] if n == 2 else args[0], 1.0])
        elif name == "rotate" and n in (1, 3):
            r = np.radians(args[0])
            t = np.array([[np.cos(r), -np.sin(r), 0], [np.sin(r), np.cos(r), 0], [0, 0, 1]], float)
            if n == 3:
                cx, cy = args[1:]
                t = (
                    np.array([[1, 0, cx], [0, 1, cy], [0, 0, 1]], float)
                    @ t
                    @ np.array([[1, 0, -cx], [0, 1, -cy], [0, 0, 1]], float)
                )
        elif name in ("skewX", "skewY") and n == 1:
            t = np.eye(3)
            t[(0, 1) if name == "skewX" else (1, 0)] = np.tan(np.radians(args[0]))
        else:
            raise SvgError(
                f"transform {text!r}: {name}({m.group(2).strip()}) is not a transform this reader knows "
                "(matrix(a b c d e f), translate(x [y]), scale(sx [sy]), rotate(a [cx cy]), skewX(a), skewY(a))"
            )
        out = out @ t
    return out


def flatten_path(d: str, k: int = CURVE_SAMPLES) -> list[np.ndarray]:
    """SVG path data -> polygons (one per subpath) in the path's own coordinates.

    M and L (and H, V) give their end point, each Q, T, C or S segment ``k`` points at t = j/k,
    j = 1..k, Z closes the subpath (the polygon is closed by filling it).  Raises ``SvgError``
    for an arc or anything unreadable."""
    tokens = path_tokens(d)
    polys: list[list[np.ndarray]] = []
    cur = np.zeros(2)
    start = np.zeros(2)
    last_ctrl, last_cmd = None, None
    i, cmd = 0, None
    t = (np.arange(1, k + 1) / k)[:, None]
    while i < len(tokens):
        if isinstance(tokens[i], str):
            cmd = tokens[i]
            i += 1
        elif cmd is None:
            raise SvgError("the path data does not start with a command (M)")
        elif cmd in "Zz":
            raise SvgError("numbers after Z")
        upper = cmd.upper()
        a = command_args(tokens, i, cmd, last_cmd)
        i += len(a)
        rel = cmd.islower() and upper != "Z"
        pts = a.reshape(-1, 2) + (cur if rel else 0.0) if upper in "MLQTCS" else None  # absolute points
        if upper == "M":
            cur = start = pts[0]
            polys.append([cur[None]])
            cmd = "l" if cmd == "m" else "L"  # further pairs are implicit line-tos
            last_ctrl, last_cmd = None, "M"
            continue
        if upper == "Z":
            cur = start
            last_ctrl, last_cmd = None, "Z"
            continue
        if last_cmd == "Z":  # a command right after Z starts a new subpath at the old one's start
            polys.append([start[None]])
        out, end, ctrl = segment_points(upper, a, pts, cur, rel, t, last_ctrl, last_cmd)
        polys[-1].append(out)
        cur, last_ctrl, last_cmd = end, ctrl, upper
    return [p for p in (np.concatenate(s) for s in polys) if len(p) >= 3]


def path_tokens(d: str) -> list[str | float]:
    """Path data -> its command letters and numbers, in order; an SvgError at anything else."""
    tokens, pos = [], 0
    while pos < len(d):
        m = _TOKEN.match(d, pos)
        if m is None:
            rest = d[pos:].strip(" \t\n\r,")
            if not rest:
                break
            raise SvgError(f"cannot read the path data at {rest[:20]!r}")
        tokens.append(m.group(1) or float(m.group(2)))
        pos = m.end()
    return tokens


def command_args(tokens: list[str | float], i: int, cmd: str, last_cmd: str | None) -> np.ndarray:
    """The numbers of the command ``cmd`` from ``tokens[i]`` on; an SvgError for an arc, for a path
    that does not start with a move, or for too few numbers."""
    upper = cmd.upper()
    if upper == "A":
        raise SvgError(
            "it uses an arc (A or a), which this reader does not flatten: "
            "draw the outline with lines and Bézier curves (a font editor's 'convert arcs' does this)"
        )
    if last_cmd is None and upper != "M":
        raise SvgError(f"the path data starts with {cmd}, not with a move (M)")
    n = _ARGS[upper]
    args = tokens[i : i + n]
    if len(args) < n or any(isinstance(a, str) for a in args):
        raise SvgError(f"{cmd} needs {n} numbers, got {sum(1 for _ in args if not isinstance(_, str))}")
    return np.array(args, float)


def segment_points(upper, a, pts, cur, rel, t, last_ctrl, last_cmd) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """(the points a drawing command H V L Q T C S adds, its end point, its last control point or None).

    ``a`` its numbers, ``pts`` them as absolute points (not for H, V), ``cur`` the current point; T and
    S reflect the last control point of a Q or T (C or S) just before them."""
    if upper in "HV":
        axis = 0 if upper == "H" else 1
        end = cur.copy()
        end[axis] = a[0] + (cur[axis] if rel else 0.0)
        return end[None], end, None
    if upper == "L":
        return pts[0][None], pts[0], None
    if upper in "QT":
        if upper == "Q":
            c1, end = pts
        else:
            c1 = 2 * cur - last_ctrl if last_cmd in ("Q", "T") else cur
            end = pts[0]
        return (1 - t) ** 2 * cur + 2 * (1 - t) * t * c1 + t**2 * end, end, c1
    if upper == "C":
        c1, c2, end = pts
    else:
        c1 = 2 * cur - last_ctrl if last_cmd in ("C", "S") else cur
        c2, end = pts
    return (1 - t) ** 3 * cur + 3 * (1 - t) ** 2 * t * c1 + 3 * (1 - t) * t**2 * c2 + t**3 * end, end, c2


def _box(root: ET.Element) -> tuple[float, float, float, float]:
    view = root.get("viewBox")
    if view is not None:
        nums = _numbers(view)
        if len(nums) != 4 or nums[2] <= 0 or nums[3] <= 0:
            raise SvgError(
                f"viewBox={view!r} is not four numbers 'min-x min-y width height' with a positive width and height"
            )
        return tuple(nums)
    sizes = []
    for key in ("width", "height"):
        m = _LENGTH.match(root.get(key, ""))
        if m is None or float(m.group(1)) <= 0:
            raise SvgError(
                f"the <svg> element has no viewBox and its {key} ({root.get(key)!r}) is not a positive "
                'number of px: give it a viewBox="min-x min-y width height" (the character\'s box)'
            )
        sizes.append(float(m.group(1)))
    return 0.0, 0.0, sizes[0], sizes[1]


def _fill_none(attrib: dict[str, str], inherited: bool) -> bool:
    style = dict(kv.split(":", 1) for kv in attrib.get("style", "").split(";") if ":" in kv)
    style = {k.strip(): v.strip() for k, v in style.items()}
    fill = style.get("fill", attrib.get("fill"))
    return inherited if fill is None or fill == "inherit" else fill == "none"


def read_svg(file: str | Path) -> list[SvgPath]:
    """Every drawn ``<path>`` of ``file`` in document order, its outline in the character box (see
    the module's docstring).  Raises ``SvgError`` for a file that cannot be read or parsed, a root
    that is not ``<svg>``, no box, a path that cannot be flattened (naming it) or no path at all."""
    file = Path(file)
    root = svg_root(file)
    found, skipped = drawn_paths(root, box_matrix(root), file)
    if not found:
        raise SvgError(
            f"{file} holds no <path> to write"
            + (f' ({skipped} drawn with fill="none": lines, not outlines)' if skipped else "")
            + ": give one filled <path> per stroke, in writing order"
        )
    return found


def svg_root(file: Path) -> ET.Element:
    """The file's ``<svg>`` element; an SvgError for a file that cannot be read, is not XML or not SVG."""
    try:
        raw = file.read_bytes()
    except OSError as e:
        raise SvgError(f"cannot read {file}: {e.strerror or e}") from None
    if not raw.strip():
        raise SvgError(f"{file} is empty")
    try:
        root = ET.fromstring(raw)
    except ET.ParseError as e:
        raise SvgError(f"{file} is not valid XML ({e})") from None
    if _local(root.tag) != "svg":
        raise SvgError(f"{file} is not an SVG file: its root element is <{root.tag}>, not <svg>")
    return root


def box_matrix(root: ET.Element) -> np.ndarray:
    """The 3x3 matrix from the file's user units to the square character box: its box fitted in, centred."""
    minx, miny, w, h = _box(root)
    side = max(w, h)
    return np.array(
        [[1 / side, 0, ((side - w) / 2 - minx) / side], [0, 1 / side, ((side - h) / 2 - miny) / side], [0, 0, 1]]
    )


def drawn_paths(root: ET.Element, to_box: np.ndarray, file: Path) -> tuple[list[SvgPath], int]:
    """(every drawn ``<path>`` under ``root`` with its outline through ``to_box`` and the transforms
    above it, the number of paths skipped for ``fill="none"``)."""
    found: list[SvgPath] = []
    seen = skipped = 0  # <path> elements met in document order; of them, drawn with fill="none"

    def walk(el: ET.Element, matrix: np.ndarray, fill_none: bool) -> None:
        nonlocal seen, skipped
        name = _local(el.tag)
        if name is None:
            return
        if name in NOT_DRAWN:  # counted, so that a path's number is its place among the file's <path> elements
            seen += sum(1 for sub in el.iter() if _local(sub.tag) == "path")
            return
        if name == "path":
            seen += 1
        where = (
            SvgPath(seen, dict(el.attrib), []).label
            if name == "path"
            else f"<{name}>" + (f" (id {el.get('id')!r})" if el.get("id") else "")
        )
        if "transform" in el.attrib:
            try:
                matrix = matrix @ parse_transform(el.get("transform"))
            except SvgError as e:
                raise SvgError(f"{file}: {where}: {e}") from None
        fill_none = _fill_none(el.attrib, fill_none)
        if name == "path":
            if fill_none:
                skipped += 1
                return
            try:
                polys = flatten_path(el.get("d", ""))
            except SvgError as e:
                raise SvgError(f"{file}: {where}: {e}") from None
            found.append(SvgPath(seen, dict(el.attrib), [p @ matrix[:2, :2].T + matrix[:2, 2] for p in polys]))
        for child in el:
            walk(child, matrix, fill_none)

    walk(root, to_box, False)
    return found, skipped


def rasterise_path(path: SvgPath, resolution: int = SVG_RESOLUTION) -> np.ndarray:
    """(resolution, resolution) uint8 {0, 1} mask of the path's outline in the character box."""
    if not path.polys:
        return np.zeros((resolution, resolution), np.uint8)
    return rasterise(path.polys, resolution).astype(np.uint8)
