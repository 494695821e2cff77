# @package _global_
# The discriminator-reward methods with learner=stable_adversarial (conf/learner/), 3 seeds each: the
# paper's reward D(written) and the paired reward D(state, written).  With learning_cosine.yaml (the
# cosine bandit with learner=stable) these are the runs of BENCHMARKS.md "With the learner settings: 3 seeds".
#   python train.py +sweep=learning [hydra/launcher=joblib hydra.launcher.n_jobs=2]
hydra:
  mode: MULTIRUN
  sweep:
    dir: multirun/learning/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      +experiment: paper,conditional_reward
      learner: stable_adversarial
      seed: 0,1,2
