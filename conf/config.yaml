# python train.py  ==  python train.py +experiment=paper : the paper's protocol on the built-in data.
defaults:
  - data: default
  - robot: default
  - env: single_step    # single_step | dense_fidelity | terminal | subaction_gan: sub-actions and the env's reward (conf/env/)
  - model: paper
  - algorithm: paper
  - learner: paper      # paper | stable | stable_adversarial | class_aware: settings beyond the paper that make it learn (conf/learner/)
  - logger: csv
  - _self_
  - budget: paper        # paper | smoke: iteration counts and sizes; after _self_ so a budget wins over the defaults here
  # the run folder is train.py's alone (calligraphy/run/folder.py): no .hydra/ or log file of Hydra's in it
  - override hydra/job_logging: none

experiment: paper        # the name of the experiment; experiment/*.yaml set it
seed: 0                  # training seed (networks, noise, sampling); data.seed fixes the data split
device: auto             # auto: cuda when torch sees a GPU, else cpu; or cpu, cuda, cuda:1
resume: null             # a run folder: continue that run from its checkpoint (its own config, with the overrides given here)
overwrite: false         # true: train into a folder that holds a run, its files moved to previous/<time>/ first
actor_init: null         # not in the paper: a run folder whose trained actor this run's actor starts from (a warm
                         # start, e.g. the paper's actor-critic from a pathwise or supervised run); null: random

run:
  log_every: 10          # iterations between metric rows (train/, time/)
  status_every_s: 5      # status.json rewritten at a log point at most this often: where, elapsed, time left, metrics
  images_every: 500      # iterations between PNG grids of states and written strokes (0: off)
  checkpoint_every: 500  # iterations between checkpoints (also at the phase change and the end)
  progress: true         # a progress bar with phase, iteration and the main metrics
  gpu_memory_fraction: auto  # a cap on this run's share of the GPU's memory, in (0, 1]; auto: 0.95 / n_jobs
                         # when several joblib runs share the GPU (hydra/launcher=one_gpu), else none; null: none
  flush_denormal: false  # true: on the CPU, floats below 1.2e-38 compute as 0 (torch.set_flush_denormal). A trained
                         # GAN holds a few thousand such values, which slow its CPU iteration by a fifth (BENCHMARKS.md);
                         # false by default since it changes a CPU run's numbers (no effect on CUDA, which flushes in its kernels' own way)

eval:
  at_end: true           # evaluate the trained actor when training ends (eval.json in the run folder)
  inception: false       # also the Inception-v3 FID (slow on a CPU; `python -m calligraphy.eval RUN` adds it later)
  samples_per_class: 600 # written strokes per class for FID (the paper's scale)
  fit: true              # the "fit" fidelity row beside the oracle: the test strokes fitted by gradient descent
                         # through the writer (python -m calligraphy.fit), cached once per data set and robot

hydra:
  output_subdir: null    # config.yaml (resolved) and run.log record the run; a refused start leaves nothing
  run:
    dir: runs/${experiment}/${hydra.job.override_dirname}/${now:%Y-%m-%d_%H-%M-%S}  # the folder names its overrides
  sweep:
    dir: multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}_${experiment}_${hydra.job.override_dirname}  # e.g. 3_ablation_nonoise_seed-0
  searchpath: [pkg://sweeps]  # sweeps/sweep/*.yaml: python train.py +sweep=table2 (README: Sweeps and launchers)
  job:
    chdir: false
    config:
      override_dirname:
        # "-" and "+", not Hydra's "=" and ",": a run folder's path must pass back unquoted as
        # resume=<folder> or write.py checkpoint=<folder>, and the override grammar reads = and , itself
        kv_sep: "-"
        item_sep: "+"
        exclude_keys: [experiment, sweep, resume, overwrite, device, run.progress, actor_init]
