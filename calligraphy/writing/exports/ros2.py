"""joint_trajectory.yaml: the joint trajectory as a ROS 2 ``trajectory_msgs/msg/JointTrajectory``.

The message's fields as YAML, the form ``ros2 topic pub`` takes (``rosidl_runtime_py``'s
``set_message_fields``), written without ROS: ``header`` (stamp 0: the controller starts on receipt),
``joint_names`` (the config's, for joints.csv's j1..j4), and one ``points`` entry per joints.csv row
(every ``every``-th and the last): ``positions`` as joints.csv's (radians, to 1e-9), ``velocities``
(to 1e-6 rad/s) their central differences in time (``numpy.gradient``; zero at the first and the last
point, where the arm is at rest), ``time_from_start`` as ``{sec, nanosec}``, ``lead_in_s`` plus the
row's time.

    ros2 topic pub --once /<controller>/joint_trajectory trajectory_msgs/msg/JointTrajectory \
        "$(cat joint_trajectory.yaml)"
"""

from __future__ import annotations

import numpy as np
import yaml

from calligraphy.config.export import Ros2Export
from calligraphy.writing.exports.source import ExportSource

__all__ = ["ARG_MAX_BYTES", "joint_trajectory_message", "joint_trajectory_yaml"]

MESSAGE = "trajectory_msgs/msg/JointTrajectory"
ARG_MAX_BYTES = 128 * 1024  # Linux's limit on one command-line argument (MAX_ARG_STRLEN): "$(cat file)" is one
NS = 10**9
DUMPER = getattr(
    yaml, "CSafeDumper", yaml.SafeDumper
)  # libyaml's emitter where PyYAML has it: the same text, 3x faster
DECIMALS = 9  # positions: joints.csv's
VELOCITY_DECIMALS = 6  # rad/s: a micro-radian a second, far below any servo's resolution


def point_rows(n: int, every: int) -> np.ndarray:
    """The joints.csv rows that become points: every ``every``-th from the first, and the last."""
    rows = np.arange(0, n, every)
    return rows if rows[-1] == n - 1 else np.append(rows, n - 1)


def joint_trajectory_message(written: ExportSource, cfg: Ros2Export) -> dict:
    """The message as plain data (ints, floats, strings, lists, dicts)."""
    t, q = written.traj.t, written.traj.joints
    qd = np.gradient(q, t, axis=0) if len(t) > 2 else np.zeros_like(q)
    qd[0] = qd[-1] = 0.0
    points = []
    for r in point_rows(len(t), int(cfg.every)):
        sec, nanosec = divmod(int(round((cfg.lead_in_s + float(t[r])) * NS)), NS)
        points.append(
            {
                "positions": [round(float(v), DECIMALS) for v in q[r]],
                "velocities": [round(float(v), VELOCITY_DECIMALS) for v in qd[r]],
                "time_from_start": {"sec": sec, "nanosec": nanosec},
            }
        )
    return {
        "header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": cfg.frame_id},
        "joint_names": list(cfg.joint_names),
        "points": points,
    }


def joint_trajectory_yaml(written: ExportSource, cfg: Ros2Export) -> bytes:
    """joint_trajectory.yaml's bytes: a comment, the header and names, then a point a line (flow style)."""
    msg = joint_trajectory_message(written, cfg)

    def flow(value) -> str:  # one line, however long
        return yaml.dump(value, Dumper=DUMPER, default_flow_style=True, width=1 << 20, sort_keys=False).strip()

    lines = [
        f"# {MESSAGE}: {written.name}, {len(msg['points'])} points, "
        f"{written.traj.duration_s:g} s after a {cfg.lead_in_s:g} s lead-in",
        f'# ros2 topic pub --once <topic> {MESSAGE} "$(cat joint_trajectory.yaml)"',
        f"header: {flow(msg['header'])}",
        f"joint_names: {flow(msg['joint_names'])}",
        "points:",
        *(f"- {flow(p)}" for p in msg["points"]),
    ]
    return ("\n".join(lines) + "\n").encode()
