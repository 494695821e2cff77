backend: csv             # one CSV per metric under <run>/logs/scalars (torchrl CSVLogger)
