# @package _global_
# The paper's learner: Table 1 and Algorithm 1 as conf/algorithm/paper.yaml and conf/model/paper.yaml give them.
# learner=stable, stable_adversarial and class_aware change what does not learn here with the paper's settings.
recipe: paper
