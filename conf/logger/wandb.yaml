backend: wandb
project: calligraphy-robot
mode: auto               # auto: online when you are logged in to wandb, else offline; or online, offline, disabled
