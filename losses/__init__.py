"""TorchRL loss modules of the method (Eq. 3-7) and its baselines; nothing here knows about the robot."""

from losses.actor import DeterministicPolicyGradientLoss
from losses.critic import RewardRegressionLoss
from losses.pathwise import PathwiseLoss
from losses.policy_gradient import PolicyGradientLoss
from losses.supervised import BehaviourCloningLoss
from losses.wgan import WGANDiscriminatorLoss, WGANGeneratorLoss

__all__ = [
    "BehaviourCloningLoss",
    "DeterministicPolicyGradientLoss",
    "PathwiseLoss",
    "PolicyGradientLoss",
    "RewardRegressionLoss",
    "WGANDiscriminatorLoss",
    "WGANGeneratorLoss",
]
