# @package _global_
# A check of the sweep machinery, not a paper result: the smoke experiment (the paper's method at
# conf/budget/smoke.yaml, seconds on a CPU) with seeds 0 and 1: 2 runs.  Tests run it under each launcher:
#   python train.py +sweep=smoke hydra/launcher=joblib hydra.launcher.n_jobs=2
#   python train.py +sweep=smoke hydra/launcher=submitit_local
# hydra.mode MULTIRUN: runs as a sweep with or without -m (sweeper params are read in multirun only).
hydra:
  mode: MULTIRUN
  sweep:
    dir: multirun/smoke/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      +experiment: smoke
      seed: 0,1
