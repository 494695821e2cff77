# @package _global_
# Not the paper's settings: what makes the single-step actor-critic learn on this robot
# (BENCHMARKS.md "Single-seed probes: what makes it learn", found on the cosine bandit).  Use it on top of any
# experiment (an experiment's own values win where both set one): `python train.py +experiment=ablation_cosine_ddpg learner=stable`.
# Each value is an option whose default is the paper's; the comments say what each replaces.
recipe: stable
model:
  critic_arch: conv            # the paper: 5 FC layers on (image, action); that critic cannot fit the
                               # reward (held-out R^2 0.37, calligraphy.tools.diagnose critic-fit) and the actor
                               # follows its gradient into saturation.  conv: the image through its own
                               # convolutions, the action through its own layers, then joined
algorithm:
  actor_lr: 0.0001             # the paper: 0.001 for every network (1e-3 also learns, a little less)
  exploration:
    type: gaussian             # the paper: one OU process shared by the batch, which moves every stroke the
    sigma: 0.1                 # same way, so the critic sees no action spread around the policy
  replay_buffer:
    enabled: true              # the paper names none; without it the actor writes one stroke for every input
    size: 50000
  actor_critic:
    critic_every: 1            # the paper: every second iteration
    critic_steps: 2            # critic steps per iteration, on replayed batches
    logits_penalty: 0.001      # keeps the sigmoid outputs off their bounds
    max_iterations: 2000       # a fixed budget: 2,000 actor-critic iterations ...
  stop:
    min_iterations: 2000       # ... which the terminal threshold (Eq. 8-10) does not cut short
