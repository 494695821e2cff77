# @package _global_
# The cosine-reward DDPG of Table 2 with learner=stable (conf/learner/stable.yaml), 3 seeds.
#   python train.py +sweep=learning_cosine [hydra/launcher=joblib hydra.launcher.n_jobs=3]
hydra:
  mode: MULTIRUN
  sweep:
    dir: multirun/learning_cosine/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      +experiment: ablation_cosine_ddpg
      learner: stable
      seed: 0,1,2
