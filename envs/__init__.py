"""The simulated robot writing module (paper, section 3.4): arm, brush, camera and the TorchRL env.

Nothing here knows about learning: the env hands out stroke images and writes actions.
"""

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


# the settings (envs.config) load with `import envs`; the parts that do the work load on first use:
# torch, Warp and OpenCV for the writer, TorchRL for the env.  A config can then be composed and
# checked (calligraphy/config/schema.py) before any of them is imported.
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
        import importlib

        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
