# python write.py image=<png> [stroke=j] : write one given stroke with the shipped writer (checkpoint=: another).
# python write.py method=fit image=<png> : the same, with waypoints fitted to the image itself (no run).
# python write.py character=永 [checkpoint=<writer>] [method=oracle|fit] : a whole character (text=... several).
# python write.py character=永 method=oracle format=csv,svg,gcode,ros2,mp4 : the trajectory in every export format.
# Outputs: waypoints.json, preview.png and the formats asked for in one out folder (calligraphy/writing/stroke.py);
# writing.gif (calligraphy/writing/stroke.py, character_writer.py); a character image adds written.png.
checkpoint: null         # the writer of method=policy (and refine's start): a shipped writer's name (best,
                         # best_all_types: calligraphy/pretrained/), a folder with model.safetensors + config.json, or
                         # a run folder of train.py (config.yaml + checkpoint.pt) or its checkpoint.pt; null: method=policy
                         # writes a stroke image with the shipped best, characters with best_all_types (DEFAULT_WRITER,
                         # DEFAULT_CHARACTER_WRITER in calligraphy/nets/writers.py); refine starts from the registered medians
image: ???               # the stroke image (png, jpg, ...): preprocessed as a user data folder's images are
stroke: null             # the class, letter (j) or Chinese name (横); needed when the model writes several classes
out: null                # the out folder; null: <image folder>/<image stem>_write/ for a stroke, ./<character>_write/
                         # for a character, ./<text>_write/<nn>_<character>/ for a text (earlier files there are replaced)
control_rate_hz: 100     # joints.csv: one row every 1 / rate seconds
format: csv              # the trajectory's files, a comma list of: csv (joints.csv), svg (strokes.svg), gcode
                         # (writing.gcode), ros2 (joint_trajectory.yaml), mp4 (writing.mp4, characters only);
                         # their settings: export.* (conf/export/default.yaml, calligraphy/writing/exports/)
# -- whole characters (give one of character, text, strokes; image= only with character=) --
character: null          # one character of the built-in data, e.g. 永; with image=: that image shows it (a scan, a
                         # photo, a font glyph: the data's strokes of it are registered to the image and its ink cut
                         # into them; outputs add written.png, the written ink in the image's frame); ? with image=:
                         # read the character from the image (image= alone does so, by method=refine: no run needed)
text: null               # several characters, one out folder each, e.g. 永字八法
font: null               # with text= or character=: each character drawn in this font (.ttf .otf .ttc .otc) and
                         # written as it draws it
font_index: 0            # the face of a font collection (.ttc): e.g. 2 for the SC face of Noto Sans CJK
strokes: null            # a folder of one character's stroke images the data lacks: 01_k.png, 02_j.png, ...; or an .svg file, one <path> per stroke
                         # (order number, underscore, cnchar type letter; every image the same character box)
method: policy           # the stroke method: policy (the run's actor, needs checkpoint) | fit (waypoints fitted to
                         # each stroke's image by gradient descent through the differentiable writer, calligraphy.fit;
                         # no run) | oracle (the data's medians and widths, no run; characters only) | refine
                         # (the run's actor, or without a run the registered medians of an image, then 60 steps
                         # of that descent); calligraphy/writing/stroke_methods.py registers them
waypoints: null          # waypoints a stroke for the methods without a run (fit, oracle, refine from an image's
                         # medians); null: RUNLESS_WAYPOINTS (12, calligraphy/writing/stroke_methods.py: a font's
                         # strokes need more than the paper's 6); a run's actor writes its own robot.n_waypoints
fallback: oracle         # method=policy, a stroke type the run was not trained on: oracle writes it (and says so
                         # in waypoints.json), error stops
resolution: 128          # the character box in pixels for the written image, its IoU and preview.png
gif_fps: 20              # writing.gif (a stroke's and a character's) and writing.mp4: frames per second of arm time
travel:                  # the moves between strokes, in the air (envs/trajectory.py)
  lift_m: 0.02           # safe height of the brush tip above the paper
  speed_m_s: 0.1         # mean speed of each air move (lift, across, lower); slowed where a joint would pass
                         # robot.geometry.max_joint_speed_deg_s
  profile: minimum_jerk  # minimum_jerk | constant
# The time law (a reading: the paper gives no writing speed).  The brush follows the writer's spline
# through the waypoints, timed by arc length (3-D: pressing counts as motion): it takes duration_s,
# or, when that is null, path length / speed_m_s.  minimum_jerk starts and stops at rest (peak speed
# 1.875 x the mean); constant moves at one speed from start to end.
speed_m_s: 0.04          # mean brush speed along the path (m/s)
duration_s: null         # seconds for the whole stroke (each stroke of a character); overrides speed_m_s when set
profile: minimum_jerk    # minimum_jerk | constant
device: auto             # auto: cuda when torch sees a GPU, else cpu; or cpu, cuda, cuda:1
invert: auto             # auto: tell dark ink on light paper from light on dark by the border pixels;
                         # false: dark ink (as a user data folder is read); true: light ink on dark
seed: 0                  # the simulated writer's seed (servo noise, camera noise, if the run's robot has any)
# limits: what one write may ask for (characters of text=, strokes, waypoints, resolution, samples, GIF
# frames, SVG and image size), each bound named in its refusal; the values and their readings are in
# calligraphy/config/limits.py, e.g. limits.max_characters=200 to write a longer text

# write.py makes no Hydra output folder or log file: its only outputs are the files above
defaults:
  - export: default      # the export formats' settings (conf/export/default.yaml)
  - limits: default        # calligraphy/config/limits.py's WriteLimits
  - _self_
  - override hydra/job_logging: none
  - override hydra/hydra_logging: none
hydra:
  output_subdir: null
  run:
    dir: .
  job:
    chdir: false
