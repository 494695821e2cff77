# @package _global_
# The paper's reward D(written) with learner=class_aware (conf/learner/class_aware.yaml), 3 seeds.
#   python train.py +sweep=learning_class_aware [hydra/launcher=joblib hydra.launcher.n_jobs=3]
hydra:
  mode: MULTIRUN
  sweep:
    dir: multirun/learning_class_aware/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      +experiment: paper
      learner: class_aware
      seed: 0,1,2
