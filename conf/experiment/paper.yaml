# @package _global_
# The paper's method and protocol: every value is the default (conf/config.yaml); this file names it.
experiment: paper
