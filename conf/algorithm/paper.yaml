# Algorithm 1 with Table 1's values.  "Epoch" in the paper reads as one mini-batch iteration.
defaults:
  - schema      # the keys and their types (calligraphy/config/schema.py); the values and their readings are here
  - _self_

name: paper
batch_size: 64           # Table 1
lr: 0.001                # Table 1, Adam for all networks
adam_betas: [0.9, 0.999] # reading: Adam's defaults (the paper names no others)
actor_lr: null           # per-network learning rates; null: `lr` (the paper uses one for all)
critic_lr: null
generator_lr: null
discriminator_lr: null

gan:
  pretrain_iterations: 2000  # p (Table 1)
  d_steps: 1                 # discriminator once ...
  g_steps: 2                 # ... and generator twice per iteration (section 3.5.1)
  lipschitz: gradient_penalty  # reading: the paper uses WGAN losses but names no constraint; or weight_clipping
  penalty_weight: 10.0
  clip_value: 0.01           # for weight_clipping
  mismatch_fraction: 0.5     # paired reward only: share of D's fakes that are mismatched real pairs (x, x')
  class_mismatch_fraction: 0.0  # not in the paper (0: off): class-conditional D only, share of D's fakes that
                             # are real strokes of another class under the label (GAN-CLS), so D checks the class

cuda_graph: auto         # not in the paper, speed only: on a GPU the actor-critic update (calligraphy/learn/ac_update.py)
                         # runs as a CUDA graph, the same function as on the CPU; false: uncaptured;
                         # true: fail where a run cannot use one (camera path, servo noise)

actor_critic:
  max_iterations: 5000       # safety cap on top of the terminal threshold
  state: generator           # state = G(z) (Algorithm 1, line 12); dataset: a data set image
  reward: discriminator      # y = D(x^) (Eq. 5); cosine: Eq. 11 between state and written image; iou;
                             # paired_discriminator: D(state, x^) (the conditional_reward experiment)
  actor_every: 1             # the actor every iteration ...
  critic_every: 2            # ... the critic every second (Algorithm 1, line 17)
  discriminator_every: 1000  # every 1,000 iterations ...
  discriminator_steps: 5     # ... the discriminator trains 5 iterations of Eq. 7
  mix_lambda: 0.05           # lambda of Eq. 7 (Table 1)
  logits_penalty: 0.0        # not in the paper: w * mean(actor logits^2), keeps the sigmoid off saturation
  invert_gradients: false    # not in the paper: Hausknecht & Stone's inverting gradients for the bounded actor (the
                             # sigmoid's derivative skipped, the push scaled by the room to the bound): no lock-up at saturation
  critic_steps: 1            # not in the paper: critic regression steps per critic update (replayed batches; needs replay_buffer)

exploration:
  type: ou                   # ou (section 3.5.2) or none; not in the paper: gaussian, N(0, sigma^2) per stroke and
                             # coordinate each iteration (the shared OU moves the whole batch alike: no local spread for the critic)
  theta: 0.15                # Table 1
  sigma: 0.2                 # Table 1
  dt: 1.0                    # reading: unit time step, as in the DDPG paper
  reset_every: 1000          # one process shared by the batch, reset every 1,000 iterations
  shared: true               # the paper: one process for the whole batch; false: one per batch position

stop:                        # the terminal threshold, Eq. 8-10
  tau_d: 0.03
  tau_s: 0.06
  lag: 100                   # compared with 100 iterations earlier
  window: 50                 # reading: means over the last 50 iterations on both sides (1: single values, as printed)
  min_iterations: 1000       # reading: not before the first discriminator refresh

replay_buffer:               # the paper names none: the critic learns from the current batch alone
  enabled: false
  size: 10000                # (state, action, reward) triples; saved in the checkpoint
  rescore: false             # not in the paper: keep the written image and re-score it with the current
                             # discriminator when sampled (a refreshed D makes stored rewards stale); D rewards only
