# @package _global_
# The paper's learner: Table 1 and Algorithm 1 as conf/algorithm/paper.yaml and conf/model/paper.yaml give them.
# learner=stable and learner=stable_adversarial change what the paper does not make learn here.
recipe: paper
