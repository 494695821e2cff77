# The settings of write.py's exports (format=csv,svg,gcode,ros2,mp4; calligraphy/writing/exports/).  Every
# value here is a field of calligraphy.config.export.ExportConfig; tests/test_exports.py checks that this
# file and the dataclass agree.  Override as export.gcode.feed_max_mm_min=3000 and so on.
defaults:
  - schema      # the keys and their types (calligraphy/config/export.py); the values and their readings are here
  - _self_

svg:                       # strokes.svg: millimetres on the writing area (viewBox 0 0 60 60 for the 0.06 m board)
  outline: true            # a filled <path> per stroke, the ink the simulated brush leaves, traced (write.py
                           # strokes=strokes.svg reads these back: each carries its order and type in its id)
  centre_line: true        # a <path> per stroke along the brush centre, fill none, stroke-width its mean width
                           # (a plotter's pen line; a separate layer, so a plotter can draw it alone)
  outline_px: 512          # the grid across the writing area the outline is traced on (0.12 mm for 60 mm)
gcode:                     # writing.gcode: G0 travel at the safe height, G1 writing, feeds from the time law
  units: mm                # mm (G21) or inch (G20): the unit of every coordinate and feed in the file
  origin_mm: [0.0, 0.0]    # machine X, Y of the writing area's bottom-left corner
  y_up: true               # machine +Y towards the top of the character (most plotters); false: +Y down, as in the SVG
  z_paper_mm: 0.0          # machine Z where the brush tip (or pen) touches the paper
  safe_height_mm: 20.0     # travel height above the paper for G0 moves (the arm's travel.lift_m is 0.02 m)
  press_scale: 1.0         # machine Z down per mm of the simulated press depth (up to robot.board.press_max,
                           # 20 mm); 0: a pen plotter, every writing move at z_paper_mm
  plunge_feed_mm_min: 3000.0  # G1 feed from the safe height down to a stroke's start
  feed_max_mm_min: 6000.0  # the machine's fastest writing feed: faster moves of the time law are slowed to it
                           # (the file's header counts them); minimum_jerk at 0.04 m/s peaks at 4500 mm/min
ros2:                      # joint_trajectory.yaml: a trajectory_msgs/msg/JointTrajectory for ros2 topic pub
  joint_names: [j1, j2, j3, j4]  # the names the arm's controller gives joints.csv's j1..j4 (radians)
  frame_id: ""             # header.frame_id (header.stamp is 0: the controller starts on receipt)
  lead_in_s: 2.0           # time_from_start of the first point: the controller's time to bring the arm there
                           # from wherever it is (ros2_controllers' trajectory controller interpolates)
  every: 1                 # a point every this many joints.csv rows (and the last); ros2 topic pub takes the file
                           # as one argument, at most 128 KiB on Linux: about 800 points at every=1
mp4:                       # writing.mp4, a character's (or a text's characters') animation, H.264
  size_px: null            # frame side in pixels; null: writing.gif's own frames (192 px, drawn once for both);
                           # a multiple of 16 draws its own (the brush render's time grows with the area)
  quality: 8               # the encoder's quality, 0 (smallest file) to 10 (best), imageio's scale
