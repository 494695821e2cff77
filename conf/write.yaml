# python write.py checkpoint=<run folder> image=<png> [stroke=j] : write one given stroke with a trained run.
# Outputs (calligraphy/write.py): waypoints.json, joints.csv, preview.png in one out folder.
method: policy           # policy: the run's trained actor; fit: waypoints fitted to the image by gradient
                         # descent through the differentiable writer (calligraphy.fit; no checkpoint)
checkpoint: ???          # a run folder of train.py (config.yaml + checkpoint.pt), or its checkpoint.pt (method=policy)
image: ???               # the stroke image (png, jpg, ...): preprocessed as a user data folder's images are
stroke: null             # the class, letter (j) or Chinese name (横); needed when the model writes several classes
                         # (Hydra's grammar wants a Chinese name quoted: 'stroke="横"')
out: null                # the out folder; null: <image folder>/<image stem>_write/ (earlier files there are replaced)
control_rate_hz: 100     # joints.csv: one row every 1 / rate seconds
# The time law (a reading: the paper gives no writing speed).  The brush follows the writer's spline
# through the waypoints, timed by arc length (3-D: pressing counts as motion): it takes duration_s,
# or, when that is null, path length / speed_m_s.  minimum_jerk starts and stops at rest (peak speed
# 1.875 x the mean); constant moves at one speed from start to end.
speed_m_s: 0.04          # mean brush speed along the path (m/s)
duration_s: null         # seconds for the whole stroke; overrides speed_m_s when set
profile: minimum_jerk    # minimum_jerk | constant
device: auto             # auto: cuda when torch sees a GPU, else cpu; or cpu, cuda, cuda:1
invert: auto             # auto: tell dark ink on light paper from light on dark by the border pixels;
                         # false: dark ink (as a user data folder is read); true: light ink on dark
seed: 0                  # the simulated writer's seed (servo noise, camera noise, if the run's robot has any)

# write.py makes no Hydra output folder or log file: its only outputs are the three above
defaults:
  - _self_
  - override hydra/job_logging: none
  - override hydra/hydra_logging: none
hydra:
  output_subdir: null
  run:
    dir: .
  job:
    chdir: false
