"""TorchRL loss modules of the method (Eq. 3-7) and its baselines; nothing here knows about the robot."""

from .actor import DeterministicPolicyGradientLoss
from .critic import RewardRegressionLoss
from .pathwise import PathwiseLoss
from .policy_gradient import PolicyGradientLoss
from .supervised import BehaviourCloningLoss
from .wgan import WGANDiscriminatorLoss, WGANGeneratorLoss

__all__ = [
    "BehaviourCloningLoss",
    "DeterministicPolicyGradientLoss",
    "PathwiseLoss",
    "PolicyGradientLoss",
    "RewardRegressionLoss",
    "WGANDiscriminatorLoss",
    "WGANGeneratorLoss",
]
