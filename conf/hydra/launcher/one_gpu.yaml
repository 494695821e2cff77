# Several runs of a sweep at a time on one GPU: joblib's local processes, each with its own CUDA
# context, time-share the card; a run's Python and kernel launches overlap the others' GPU work.
#   python train.py +sweep=fidelity hydra/launcher=one_gpu [hydra.launcher.n_jobs=5]
# Each run caps its CUDA memory at 0.95 / n_jobs of the card (run.gpu_memory_fraction: auto).
# n_jobs: 5, the five methods of +sweep=fidelity side by side (a reading). Measured with n_jobs=8 on one H100 80GB
# with 16 CPU cores: the 15 runs of +sweep=fidelity eval.inception=true in 215 s, GPU busy 76% of the time, 21.7 GB
# at the peak (BENCHMARKS.md, "A whole sweep on one GPU"); other values have not been timed.
defaults:
  - joblib

n_jobs: 5
