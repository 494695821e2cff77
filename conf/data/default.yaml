# The stroke data set (design.md section 2; paper section 4.1).
defaults:
  - schema      # the keys and their types (calligraphy/config/schema.py); the values and their readings are here
  - _self_

classes: [j, l, h, s, e, k]  # 横, 捺, 竖提, 撇, 横撇/横钩, 点: the six strokes of the paper's Fig. 7;
                             # any cnchar letters or Chinese names, or "all"
max_per_class: 600           # the paper's scale (">500 per class, >3,500 in all"); null takes all
test_fraction: 0.2           # held-out characters (split by character, so none is in both)
seed: 0                      # selection and split seed (independent of the training seed)
resolution: ${robot.resolution}
normalisation: crop          # crop: the stroke's bounding box fills the image; char_box: its place in the character
margin: 0.125                # the blank border round the ink in the crop frame, a fraction of the side (CROP_MARGIN in calligraphy/config/schema.py)
folder: null                 # a folder of your own images (one sub-folder per class) instead of the built-in data
