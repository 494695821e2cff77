# Networks of sections 3.2 and 3.3.  The paper fixes the layer counts and the input/output sizes
# (generator 128 -> 1,024; discriminator 1,024 -> 1; actor -> 18, sigmoid; critic 1,048 -> 1, five
# FC layers) but no widths.  Reading: the widths below, chosen so the paper protocol runs in minutes
# on a 2-core CPU (design.md 7: 64/128 channels and 1,024-wide layers cost 131 ms per actor-critic
# iteration there); widen them for a GPU run, they are plain overrides (model.critic_hidden=1024).
defaults:
  - schema      # the keys and their types (calligraphy/config/schema.py); the values and their readings are here
  - _self_

noise_dim: 128                   # z (section 3.2)
generator_channels: [64, 32]     # FC -> 64x8x8 -> ConvT 32x16x16 -> ConvT 1x32x32
discriminator_channels: [32, 64] # Conv 32x16x16 -> Conv 64x8x8 (shared with the actor)
discriminator_hidden: 256        # the first of the two FC layers
actor_hidden: 256
critic_hidden: 256
critic_layers: 5                 # five fully connected layers (section 3.3)
critic_arch: mlp                 # mlp: the paper's FC layers on (image, action). Not in the paper: action_embedding
                                 # (image and action each encoded before they meet) or conv (the image through the
                                 # critic's own 2-conv trunk): the 5-FC critic fits the reward poorly (diagnose critic-fit)
leaky_slope: 0.2                 # leaky ReLU everywhere but output layers
conditional: true                # a label embedding in every network: one model writes all six strokes
embed_dim: 16
actor_trains_trunk: false        # reading: the actor reads the shared convolutions, gradient stopped
