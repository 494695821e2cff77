"""Forward kinematics of the 4-DOF writing arm as a Warp kernel over (batch, path sample).

Geometry (see ``envs.arm.ArmGeometry``): base yaw j1 about the vertical axis; shoulder j2 and elbow
j3 in the vertical plane (j2 from the horizontal, j3 relative to the upper arm); the wrist j4 is held
fixed while writing and a parallelogram keeps the brush vertical, so the tip hangs ``brush_length``
below the wrist, ``tool_offset`` further out along the arm's radial direction.

The kernel is straight-line code, so Warp's generated adjoint is its exact gradient
(``envs.arm.forward_kinematics_warp`` launches it with ``adjoint=True`` in the backward pass).  One
kernel per scalar type: float32 for the robot, float64 for finite-difference gradient checks.
"""

import functools

import warp as wp


@functools.cache
def fk_kernel(scalar=wp.float32):
    vec3 = wp.types.vector(length=3, dtype=scalar)

    @wp.kernel(module="unique")
    def forward_kinematics(
        joints: wp.array2d(dtype=vec3),  # (B, S) radians: j1, j2, j3
        shoulder_height: scalar,
        upper_arm: scalar,
        forearm: scalar,
        tool_offset: scalar,
        brush_length: scalar,
        tips: wp.array2d(dtype=vec3),  # (B, S) metres in the base frame
    ):
        b, s = wp.tid()
        q = joints[b, s]
        reach = upper_arm * wp.cos(q[1]) + forearm * wp.cos(q[1] + q[2]) + tool_offset
        height = shoulder_height + upper_arm * wp.sin(q[1]) + forearm * wp.sin(q[1] + q[2]) - brush_length
        tips[b, s] = vec3(reach * wp.cos(q[0]), reach * wp.sin(q[0]), height)

    return forward_kinematics


forward_kinematics = fk_kernel(wp.float32)
