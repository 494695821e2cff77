# The paper's env: a stroke in one step (Algorithm 1).  The paper's learners take their reward from
# algorithm.actor_critic.reward, so env.reward stays null for them.
defaults:
  - schema      # the keys and their types (calligraphy/config/schema.py EnvConfig)
  - _self_

sub_actions: 1   # K: the steps a stroke is written in, each the next robot.n_waypoints / K waypoints (a divisor of it)
reward: null     # algorithm=ddpg|td3|sac|ppo only: iou, cosine (Eq. 11) or discriminator (the sub-action GAN's D(canvas | t, class))
timing: terminal # terminal: the score of the finished stroke; dense: its change over each step; per_step: the score after each step
