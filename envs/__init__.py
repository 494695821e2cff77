"""The simulated robot writing module (paper, section 3.4): arm, brush, camera and the TorchRL env.

Nothing here knows about learning: the env hands out stroke images and writes actions.
"""

from .arm import Arm, ArmGeometry, BoardFrame, ServoModel, UnreachableWaypointError
from .brush import BrushConfig
from .camera import Camera, CameraConfig
from .writer import RobotWriter, WriterConfig, Written

__all__ = [
    "Arm",
    "ArmGeometry",
    "BoardFrame",
    "BrushConfig",
    "Camera",
    "CameraConfig",
    "CalligraphyEnv",
    "RobotWriter",
    "ServoModel",
    "UnreachableWaypointError",
    "WriterConfig",
    "Written",
]


def __getattr__(name):
    # the env pulls in torchrl; keep `import envs` light for users of the writer alone
    if name == "CalligraphyEnv":
        from .env import CalligraphyEnv

        return CalligraphyEnv
    raise AttributeError(name)
