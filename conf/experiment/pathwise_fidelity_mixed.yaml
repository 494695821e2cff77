# @package _global_
# pathwise_fidelity on augmented data set strokes and, for half of each batch, strokes the robot itself
# wrote from smooth random actions (cropped as the data are): the fidelity reward needs no labels, so
# any stroke image can teach the actor; for strokes unlike the data set's (other hands, pens).
defaults:
  - pathwise_fidelity
  - _self_
experiment: pathwise_fidelity_mixed
algorithm:
  pathwise:
    augment: true
    self_written_fraction: 0.5
