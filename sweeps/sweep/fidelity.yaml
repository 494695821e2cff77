# @package _global_
# Every method, 3 seeds each (15 runs): the methods of Table 2 and Table 3 plus conditional_reward
# (not a paper method: see conf/experiment/conditional_reward.yaml), for FID and fidelity tables of
# every method (eval.json per run: FID/KID per class and the held-out IoU / waypoint distance).
#   python train.py +sweep=fidelity [budget=smoke] [hydra/launcher=...]
# hydra.mode MULTIRUN: runs as a sweep with or without -m (sweeper params are read in multirun only).
hydra:
  mode: MULTIRUN
  sweep:
    dir: multirun/fidelity/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      +experiment: paper,ablation_nonoise,ablation_cosine_ddpg,baseline_chao_gan,conditional_reward
      seed: 0,1,2
