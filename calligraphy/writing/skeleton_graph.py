"""A character's skeleton as strokes: junctions crossed by the direction of travel, corners by the writing rules.

``skeleton_strokes(ink)`` takes a character's ink in its square box and returns its strokes as polylines
(pixel x, y of the box, each in writing direction):

1. **Skeleton** (Zhang-Suen thinning, ``calligraphy.fit.skeleton.thin``) and its graph: junctions (pixels
   of three or more skeleton neighbours, clustered), ends, and the pixel paths between them (edges).
   Spurs (an edge from a junction to a free end shorter than 1.5 times the stroke's width there) are thinning's
   artefacts of a stroke's corner or end and are dropped.
2. **Junctions by the direction of travel**: at each junction the edges are paired greedily by how
   straight one continues the other (the angle between their directions leaving the junction, within
   ``MAX_BEND_DEG`` of a straight line); a paired edge is the same stroke crossing, an unpaired one a
   stroke ending there.  Chains of paired edges are the candidate strokes.
3. **Corners by the writing rules**: a stroke goes right, down, down-left, down-right, or up-right
   (a rising 提 or a hook); each chain is simplified to segments and cut where a segment runs left or
   up (no stroke is written so), and the cut-off piece is turned round (a 口's bottom written left to
   right, its left side top to bottom).  A turn right then down (横折), down then right (竖折) stays one stroke.
"""

from __future__ import annotations

import cv2
import numpy as np
import torch

from calligraphy.fit.skeleton import thin

NEIGHBOURS = [(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)]
MAX_BEND_DEG = 60.0  # two edges at a junction within this of a straight line are one stroke crossing it (45: 43% of data glyphs within one stroke of the count, 60: 60%)
TANGENT_PX = 6  # an edge's direction at a junction: from its end to the pixel this far along it
SIMPLIFY_PX = 2.5  # Douglas-Peucker tolerance of a chain before its corners are read
HOOK_SHARE = 0.3  # a last segment running up (a hook, 钩) shorter than this share of the stroke stays in it


def neighbour_count(skel: np.ndarray) -> np.ndarray:
    k = np.ones((3, 3), np.float32)
    k[1, 1] = 0
    return cv2.filter2D(skel.astype(np.float32), -1, k, borderType=cv2.BORDER_CONSTANT).astype(int) * skel


def order_pixels(pixels: set[tuple[int, int]], start: tuple[int, int]) -> list[tuple[int, int]]:
    """The pixels of one thin path (y, x) from ``start``, each to its unvisited neighbour in turn."""
    path, seen = [start], {start}
    while True:
        y, x = path[-1]
        nxt = [(y + dy, x + dx) for dy, dx in NEIGHBOURS if (y + dy, x + dx) in pixels and (y + dy, x + dx) not in seen]
        if not nxt:
            return path
        # a 4-neighbour before a diagonal one: the path's next pixel, not the one after it
        nxt.sort(key=lambda p: abs(p[0] - y) + abs(p[1] - x))
        path.append(nxt[0])
        seen.add(nxt[0])


def edges_of(skel: np.ndarray) -> tuple[list[np.ndarray], list[list[int]], np.ndarray]:
    """(each edge's pixels (L, 2) as x, y in order; per edge the junction at each of its two ends, -1 for a
    free end; the junction label map)."""
    count = neighbour_count(skel)
    junction = (count >= 3) & skel
    _, jlab = cv2.connectedComponents(junction.astype(np.uint8), connectivity=8)
    rest = skel & ~junction
    n, lab = cv2.connectedComponents(rest.astype(np.uint8), connectivity=8)
    edges, ends = [], []
    h, w = skel.shape
    for e in range(1, n):
        ys, xs = np.nonzero(lab == e)
        pixels = set(zip(ys.tolist(), xs.tolist()))
        inside = {p: sum((p[0] + dy, p[1] + dx) in pixels for dy, dx in NEIGHBOURS) for p in pixels}
        tips = [p for p, c in inside.items() if c <= 1]
        start = min(tips) if tips else min(pixels)  # a loop with no junction: from its top pixel
        path = order_pixels(pixels, start)

        def touching(p):
            for dy, dx in NEIGHBOURS:
                yy, xx = p[0] + dy, p[1] + dx
                if 0 <= yy < h and 0 <= xx < w and jlab[yy, xx] > 0:
                    return int(jlab[yy, xx])
            return -1

        edges.append(np.array([(x, y) for y, x in path], np.float64))
        ends.append([touching(path[0]), touching(path[-1])] if tips else [-1, -1])
    return edges, ends, jlab


def tangent(edge: np.ndarray, at_end: int) -> np.ndarray:
    """Unit direction of ``edge`` leaving its end ``at_end`` (0: first pixel, 1: last)."""
    pts = edge if at_end == 0 else edge[::-1]
    d = pts[min(TANGENT_PX, len(pts) - 1)] - pts[0]
    n = np.linalg.norm(d)
    return d / n if n > 0 else np.zeros(2)


def pair_at_junctions(edges, ends) -> dict[tuple[int, int], tuple[int, int]]:
    """(edge, end) -> (edge, end) continuing it straight through their junction."""
    at: dict[int, list[tuple[int, int]]] = {}
    for e, pair in enumerate(ends):
        for end, j in enumerate(pair):
            if j > 0:
                at.setdefault(j, []).append((e, end))
    links = {}
    limit = np.cos(np.radians(MAX_BEND_DEG))
    for incident in at.values():
        options = []
        for i, a in enumerate(incident):
            for b in incident[i + 1 :]:
                if a[0] == b[0]:
                    continue
                straight = -float(tangent(edges[a[0]], a[1]) @ tangent(edges[b[0]], b[1]))
                if straight >= limit:
                    options.append((straight, a, b))
        for _, a, b in sorted(options, key=lambda o: -o[0]):
            if a not in links and b not in links:
                links[a], links[b] = b, a
    return links


def chains(edges, links) -> list[np.ndarray]:
    """Edges joined through their links into polylines (x, y)."""
    used, out = set(), []
    starts = [(e, end) for e in range(len(edges)) for end in (0, 1) if (e, end) not in links]
    starts += [(e, 0) for e in range(len(edges))]  # what is left are loops of linked edges
    for e, end in starts:
        if e in used:
            continue
        parts = []
        while e not in used:
            used.add(e)
            parts.append(edges[e] if end == 0 else edges[e][::-1])
            nxt = links.get((e, 1 - end))
            if nxt is None:
                break
            e, end = nxt
        out.append(np.concatenate(parts))
    return out


def heading(d: np.ndarray) -> str:
    """A segment's direction: 'left' or 'up' (no stroke is written so), else 'ok'."""
    angle = np.degrees(np.arctan2(d[1], d[0])) % 360  # image frame: 0 right, 90 down
    if 157.5 <= angle < 202.5:
        return "left"
    if 247.5 <= angle < 292.5:
        return "up"
    return "ok"


def written_pieces(chain: np.ndarray) -> list[np.ndarray]:
    """One chain cut at the corners no stroke turns (a segment running left or up), each piece in writing direction."""
    if len(chain) < 3:
        return [chain]
    corners = cv2.approxPolyDP(chain.astype(np.float32).reshape(-1, 1, 2), SIMPLIFY_PX, False)[:, 0]
    if heading(corners[1] - corners[0]) != "ok" and heading(corners[0] - corners[1]) == "ok":
        chain, corners = chain[::-1], corners[::-1]
    index = [int(np.argmin(np.linalg.norm(chain - c, axis=1))) for c in corners]
    total = float(np.linalg.norm(np.diff(chain, axis=0), axis=1).sum())
    pieces, start = [], 0
    for k in range(1, len(corners)):
        d = corners[k] - corners[k - 1]
        last_hook = k == len(corners) - 1 and np.linalg.norm(d) < HOOK_SHARE * total
        if heading(d) != "ok" and not last_hook:
            if index[k - 1] > start:
                pieces.append(chain[start : index[k - 1] + 1])
            pieces.append(chain[index[k - 1] : index[k] + 1][::-1])
            start = index[k]
    if start < len(chain) - 1:
        pieces.append(chain[start:])
    return [p for p in pieces if len(p) >= 2] or [chain]


def prune_spurs(edges, ends, width: np.ndarray):
    """Drop edges from a junction to a free end shorter than the stroke's width at that junction."""
    keep = []
    for e, (edge, (a, b)) in enumerate(zip(edges, ends)):
        if (a > 0) != (b > 0):
            at = edge[0] if a > 0 else edge[-1]
            if len(edge) < 3 * width[int(at[1]), int(at[0])] + 1:
                continue
        keep.append(e)
    return [edges[e] for e in keep], [ends[e] for e in keep]


def skeleton_strokes(ink: np.ndarray, min_px: float = 2.0) -> list[np.ndarray]:
    """(S, S) {0, 1} ink of a character box -> its strokes, (L, 2) pixel polylines (x, y) in writing direction."""
    skel = thin(torch.from_numpy(ink.astype(np.float32))[None])[0].numpy()
    width = cv2.distanceTransform(ink.astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    strokes = []
    dots = skel & (neighbour_count(skel) == 0)  # a skeleton of one pixel: a dot
    strokes += [np.array([[x, y], [x, y]], np.float64) for y, x in zip(*np.nonzero(dots))]
    edges, ends, _ = edges_of(skel & ~dots)
    edges, ends = prune_spurs(edges, ends, width)
    for chain in chains(edges, pair_at_junctions(edges, ends)):
        strokes += written_pieces(chain)
    lengths = [np.linalg.norm(np.diff(s, axis=0), axis=1).sum() for s in strokes]
    return [s for s, n in zip(strokes, lengths) if n >= min_px or len(strokes) == 1]
