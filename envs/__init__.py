"""The simulated robot writing module (paper, section 3.4): arm, brush, camera and the TorchRL env.

Nothing here knows about learning: the env hands out stroke images and writes actions.
"""

import importlib

from envs.config import ArmGeometry, BoardFrame, BrushConfig, CameraConfig, ServoModel, WriterConfig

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


# the settings (envs.config) load with `import envs` (0.03 s); the parts that do the work load on first
# use: torch, Warp and OpenCV for the writer, TorchRL for the env (3 s in all).  A config can then be
# composed and checked (calligraphy/config/schema.py, calligraphy/config/check.py) before any of them is imported.
_LAZY = {
    "Arm": "arm",
    "UnreachableWaypointError": "arm",
    "Camera": "camera",
    "RobotWriter": "writer",
    "Written": "writer",
    "CalligraphyEnv": "env",
}


def __getattr__(name):
    if name in _LAZY:
        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
