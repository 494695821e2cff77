"""The paper's FID values: a reference to compare against, not results of this repository.

Wu, R., Zhou, C., Chao, F., Yang, L., Lin, C-M. and Shang, C. (2020), "Integration of an actor-critic
model and generative adversarial networks for a Chinese calligraphy robot", Neurocomputing 388,
12-23, doi 10.1016/j.neucom.2020.01.043:
- Table 2 (section 4.3, "Ablation experiments"): "FID values of the writing results and baselines";
- Table 3 (section 4.4, "Comparative analysis"): "FID value comparison of our model and the
  comparison models" (the GAN method of Chao et al. [35]).
Copied digit for digit from the paper's text (../shared/paper/000_fa1ae38f703a34ce.txt).  Lower is
better; the paper computes the FID between the training set and the strokes each method writes.

The paper's rows are "Stroke 1" .. "Stroke 6" (Fig. 7 labels six strokes 1 to 6 without naming
them).  STROKE_CLASSES reads Stroke i as the i-th class of conf/data/default.yaml's list
[j, l, h, s, e, k] = 横, 捺, 竖提, 撇, 横撇/横钩, 点: a reading, not something the paper states.
"""

from __future__ import annotations

STROKE_CLASSES = ("j", "l", "h", "s", "e", "k")  # paper's Stroke 1..6, in order (a reading, see above)

# our experiment name (conf/experiment/*.yaml) -> the paper's column name
METHOD_LABELS = {
    "paper": "Our method",
    "ablation_nonoise": "No-noise method",
    "ablation_cosine_ddpg": "DDPG method",
    "baseline_chao_gan": "GAN method",
}

# experiment name -> FID of Stroke 1..6
TABLE2 = {
    "paper": (62.14, 61.11, 55.24, 62.45, 53.51, 56.04),
    "ablation_nonoise": (64.80, 68.04, 61.15, 72.12, 54.58, 59.73),
    "ablation_cosine_ddpg": (85.89, 91.69, 93.70, 88.02, 92.67, 94.39),
}
TABLE3 = {
    "paper": (62.14, 61.11, 55.24, 62.45, 53.51, 56.04),
    "baseline_chao_gan": (59.62, 60.82, 58.49, 56.19, 64.89, 57.77),
}

TABLES = {
    "Table 2": {"section": "4.3, ablation experiments", "values": TABLE2},
    "Table 3": {"section": "4.4, comparative analysis", "values": TABLE3},
}
