# The paper's proposed remedy (section 5), not built there: a discriminator of partial strokes, D(canvas | t, class),
# trained on the first t/K of the data's strokes (calligraphy/learn/partial_strokes.py) against the policy's canvases;
# each step is paid the change of D's score over it (reading: as Learning to Paint pays its WGAN reward; per_step:
# the score itself).  With sub_actions: 1 it is the paper's D(written | label) reward, written by a stock algorithm.
defaults:
  - single_step
  - _self_

reward: discriminator
timing: dense
