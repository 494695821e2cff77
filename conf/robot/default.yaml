# The simulated robot writing module (paper section 3.4; design.md section 3).  Every value here is
# a field of envs.WriterConfig; tests/test_config.py checks that this file and the dataclass agree.
defaults:
  - schema      # the keys and their types (calligraphy/config/schema.py); the values and their readings are here
  - _self_

n_waypoints: 6            # i in the paper: the actor outputs 3 * i = 18 numbers
interpolation: catmull_rom  # reading: the paper does not say how the arm moves between waypoints;
                          # a Catmull-Rom spline passes through them smoothly ("linear": straight segments)
samples_per_segment: 8    # dense path samples between two waypoints (IK + FK run on each)
resolution: 32            # the discriminator's input (section 3.5.1)
path: fast                # fast: render straight at `resolution`; camera: board -> 1920x1080 frame -> OpenCV
binarize: true            # the paper's camera module binarises (section 3.4, step 2)
renderer: warp            # warp kernel, or torch (the same ink field in plain torch; slow, for checks)
on_unreachable: error     # error: name the unreachable waypoint; clamp: clamp joints and flag the stroke
geometry:                 # a desktop 4-DOF arm (Dobot Magician class); metres and degrees
  shoulder_height: 0.10
  upper_arm: 0.135
  forearm: 0.147
  tool_offset: 0.06
  brush_length: 0.10
  j1_limits: [-90.0, 90.0]
  j2_limits: [-10.0, 90.0]
  j3_limits: [-155.0, -5.0]
  j4: 0.0                 # the wrist is fixed while writing (section 3.4)
  max_joint_speed_deg_s: 320.0  # j1..j3 (the Dobot Magician's rating): write.py's trajectories never step faster
board:
  centre: [0.22, 0.0]     # writing area centre in the arm's base frame (m)
  side: 0.06              # the square area the camera crops (m)
  press_max: 0.02         # press depth at z = 1 (m)
servo:
  noise_deg: 0.0          # Gaussian joint noise per path sample (off: the paper models none)
  backlash_deg: 0.0       # joint dead band
brush:
  # Width law r = r_min + (r_max - r_min) * z in units of the area's side.  With side 0.06 m and
  # press_max 0.02 m this is a 1.4 mm tip and a width of 1.1 x the press depth (real brushes: 0.6-1.2).
  # r_max covers the widest 点 of the data set (95th percentile half-width 0.19 under crop normalisation).
  r_min: 0.012
  r_max: 0.2
  shape: teardrop         # or disc
  # Calibrated with `python -m calligraphy.tools.oracle --calibrate` on the training split: longer or
  # blunter tails lower the oracle IoU (a 1.6 tail: -0.004); 1.25 keeps a visible pointed entry at
  # 0.0005 below the plain disc.
  tail_length: 1.25       # tail length / radius
  tail_tip: 0.0           # tail tip radius / radius
  edge_px: 1.0            # soft edge width in output pixels
  ink_launch: auto        # blocks (a thread block per stroke, capsules in shared memory) or tiles; same ink
  tile_px: [4, 4]         # for ink_launch=tiles: culling tiles, width x height in pixels ([0, 0]: the full loop); same ink;
                          # 4 x 4 is the tiled launch's fastest on the 2-core CPU (BENCHMARKS.md, "The brush kernel")
  block_group: 0          # ink_launch=blocks: pixels a thread; 0: the device's (4 on a CPU, 2 on a GPU: envs/brush.py)
  block_threads: 0        # ink_launch=blocks: threads a stroke's block on a GPU; 0: the device's (64)
camera:
  board_resolution: 256
  board_margin: 0.125
  project: true           # project into a camera frame (homography, light, noise) before preprocessing
  frame_size: [1920, 1080]  # the paper's camera
  area_corners: [[700.0, 260.0], [1230.0, 275.0], [1250.0, 820.0], [680.0, 800.0]]
  paper: 0.9
  ink: 0.1
  light_gradient: 0.25
  noise_std: 0.03
  threshold: 0.5
