"""Forward kinematics of the 4-DOF writing arm as a Warp kernel over (batch, path sample).

Geometry (see ``envs.arm.ArmGeometry``): base yaw j1 about the vertical axis; shoulder j2 and elbow
j3 in the vertical plane (j2 from the horizontal, j3 relative to the upper arm); the wrist j4 is held
fixed while writing and a parallelogram keeps the brush vertical, so the tip hangs ``brush_length``
below the wrist, ``tool_offset`` further out along the arm's radial direction.
"""

import warp as wp


@wp.kernel
def forward_kinematics(
    joints: wp.array2d(dtype=wp.vec3),  # (B, S) radians: j1, j2, j3
    shoulder_height: float,
    upper_arm: float,
    forearm: float,
    tool_offset: float,
    brush_length: float,
    tips: wp.array2d(dtype=wp.vec3),  # (B, S) metres in the base frame
):
    b, s = wp.tid()
    q = joints[b, s]
    reach = upper_arm * wp.cos(q[1]) + forearm * wp.cos(q[1] + q[2]) + tool_offset
    height = shoulder_height + upper_arm * wp.sin(q[1]) + forearm * wp.sin(q[1] + q[2]) - brush_length
    tips[b, s] = wp.vec3(reach * wp.cos(q[0]), reach * wp.sin(q[0]), height)
