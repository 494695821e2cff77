# Not in the paper: the actor trained through the differentiable writer instead of a critic
# (calligraphy/learners/pathwise.py).  Table 1's shared values come from paper.yaml, so the comparison with the
# paper's method differs in what carries the reward's gradient to the actor: the exact writer here,
# a critic that regresses the reward (Eq. 5-6) there.
defaults:
  - paper
  - _self_

name: pathwise
pathwise:
  reward: discriminator    # discriminator: the paper's D(written | label), actor + robot as a GAN's generator;
                           # pair: the paired D(state, written) of conditional_reward; fidelity: soft IoU and
                           # chamfer terms to the state (calligraphy/fit/objective.py), no discriminator
  d_steps: 1               # D's steps of Eq. 7 on the robot's writing per actor step (discriminator, pair): D keeps
                           # judging what the robot writes now, as a WGAN critic judges its generator
  straight_through: true   # D sees the binarised stroke (as it saw the binary data set), the actor gets the soft
                           # ink's gradient; false: D sees the soft ink
  chamfer_weight: 1.0      # fidelity: weight of the chamfer terms at the start ...
  chamfer_until: 0.5       # ... decaying to 0 by this fraction of max_iterations (then the soft IoU alone)
  augment: false           # fidelity: true trains on random variations of the data set's strokes (rotation, scale,
                           # shift, thinner or thicker: calligraphy/learners/pathwise.py augment_strokes), for strokes of other hands
  self_written_fraction: 0.0  # fidelity: share of each batch's states that are the robot's own writing of smooth
                           # random strokes, cropped as the data are (any stroke can be a state: the reward needs no label)
  discriminator_weight: 0.0  # fidelity: add this weight x D(written | label) to the reward (0: fidelity alone); > 0 trains
                           # D on the robot's writing (d_steps) as the discriminator reward does (not in the paper)
actor_critic:
  max_iterations: 2000     # the only stop: Eq. 8-10 watch a critic loss this learner does not have
exploration:
  type: none               # the gradient is exact: no exploration noise is needed to estimate it
