# @package _global_
# learner=stable_adversarial plus class negatives for the class-conditional discriminator: a quarter of
# D's fakes are real strokes of another class under the label (GAN-CLS's mismatched negatives, Reed et
# al. 2016, for a class label).  D trained only real-vs-generated within each class barely tells the
# classes apart (`python -m calligraphy.tools.diagnose discriminator-labels RUN`), so the paper's reward
# D(written, label) let the actor write one stroke for every class.  `python train.py learner=class_aware`.
# The fraction 0.25 was chosen on one seed (seed 1: 0.25 against 0.5; BENCHMARKS.md "Class negatives for the paper's reward").
defaults:
  - stable_adversarial
recipe: class_aware
algorithm:
  gan:
    class_mismatch_fraction: 0.25  # the paper: 0 (D sees G(z) only as its fakes, in pre-training and refreshes)
