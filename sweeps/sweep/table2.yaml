# @package _global_
# Paper Table 2 (section 4.3, ablation experiments): FID of what the trained actor writes, per stroke class, for
# "Our method" (paper), "No-noise" (ablation_nonoise: no OU exploration noise) and the "DDPG method"
# (ablation_cosine_ddpg: cosine-similarity reward instead of the GAN), 3 seeds each: 9 runs.
#   python train.py +sweep=table2                          # the paper's budget, serially (hydra/launcher=basic)
#   python train.py +sweep=table2 budget=smoke             # the same 9 runs at toy sizes (seconds each)
#   python train.py +sweep=table2 hydra/launcher=joblib hydra.launcher.n_jobs=3   # 3 at a time
# hydra.mode MULTIRUN: runs as a sweep with or without -m (sweeper params are read in multirun only).
hydra:
  mode: MULTIRUN
  sweep:
    dir: multirun/table2/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      +experiment: paper,ablation_nonoise,ablation_cosine_ddpg
      seed: 0,1,2
