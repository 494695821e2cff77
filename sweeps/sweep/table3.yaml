# @package _global_
# Paper Table 3 (section 4.4, comparative analysis): FID per stroke class of "Our method" (paper) against the
# GAN-based calligraphy robot of Chao et al. [35] (baseline_chao_gan: a stochastic policy gradient
# through the GAN), 3 seeds each: 6 runs.
#   python train.py +sweep=table3 [budget=smoke] [hydra/launcher=joblib hydra.launcher.n_jobs=2]
# hydra.mode MULTIRUN: runs as a sweep with or without -m (sweeper params are read in multirun only).
hydra:
  mode: MULTIRUN
  sweep:
    dir: multirun/table3/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      +experiment: paper,baseline_chao_gan
      seed: 0,1,2
