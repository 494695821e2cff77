"""The trajectory in the formats robots, plotters and players read (``write.py format=...``).

One module a format, each reading an ``ExportSource`` (the written trajectory and what describes it;
``source.py``): ``svg`` (strokes.svg), ``gcode`` (writing.gcode), ``ros2`` (joint_trajectory.yaml),
``video`` (writing.mp4); joints.csv stays ``calligraphy.writing.outputs``'.  ``formats`` names them and
writes the ones asked for; their settings are ``calligraphy.config.export``'s.
"""
