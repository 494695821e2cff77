# @package _global_
# Section 4.3 ablation: the paper's method without the OU exploration noise (Table 2, "No-noise").
experiment: ablation_nonoise
algorithm:
  exploration:
    type: none
