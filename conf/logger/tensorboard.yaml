backend: tensorboard     # <run>/logs, for `tensorboard --logdir runs`
