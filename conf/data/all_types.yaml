# Every cnchar stroke type a character needs, so method=policy can write whole characters
# (python write.py character=永 checkpoint=RUN): the 23 types with at least 100 strokes in the data
# (python -m calligraphy.data stats --classes all --max-per-class none), up to 600 each as in the
# default six.  The three rare ones are left out rather than merged into a parent, whose class they
# would blur: q 横折折折 (1 stroke), x 竖折撇/竖折折 (10), v 横折折/横折弯 (47).  A character writer
# falls back for them: fallback=oracle (the default) writes such a stroke by its oracle waypoints and
# says so in waypoints.json, fallback=error stops (calligraphy/writing/stroke_methods.py).
defaults:
  - default
  - _self_
classes: [a, b, c, d, e, f, g, h, i, j, k, l, m, n, o, p, r, s, t, u, w, y, z]
