# @package _global_
# The paper's budget: Table 1's iteration counts and batch, 600 strokes per class (conf/config.yaml
# and conf/algorithm/paper.yaml hold the values; this file only names the choice).
