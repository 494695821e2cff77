"""The arm's whole path in one Warp kernel over (batch, path sample): board target -> base frame ->
closed-form IK (elbow up) -> reach and joint-limit check -> joints clamped to the limits -> forward
kinematics -> board frame.

The same arithmetic as ``envs.arm`` does with torch ops (``BoardFrame.to_base``,
``inverse_kinematics``, ``clamp_joints``, ``forward_kinematics_warp``, ``BoardFrame.from_base``), fused:
on a GPU those are some forty small kernels a write, here one.  It is straight-line code (the clamps
are min / max), so Warp's generated adjoint is its gradient, as torch's autograd is for the ops.  It
holds for an ideal arm only: servo noise and backlash act between IK and FK on the host's random
stream, and those writes take the op-by-op path.
"""

import functools

import warp as wp


@functools.cache
def arm_path_kernel(scalar=wp.float32):
    vec3 = wp.types.vector(length=3, dtype=scalar)

    @wp.kernel(module="unique")
    def arm_path(
        targets: wp.array2d(dtype=vec3),  # (B, S) board targets u, v, z (z: press depth / press_max)
        geometry: wp.array(dtype=scalar),  # shoulder height, upper arm, forearm, tool offset, brush length
        board: wp.array(dtype=scalar),  # centre x, centre y, side, press_max
        limits: wp.array(dtype=scalar),  # j1 low, j1 high, j2 low, j2 high, j3 low, j3 high (radians)
        tips: wp.array2d(dtype=vec3),  # (B, S) out: where the brush tip went, board frame u, v, z
        bad: wp.array2d(dtype=wp.int32),  # (B, S) out: 1 where the target is out of reach or limits (then clamped)
    ):
        b, s = wp.tid()
        t = targets[b, s]
        shoulder = geometry[0]
        l2 = geometry[1]
        l3 = geometry[2]
        tool = geometry[3]
        brush = geometry[4]
        cx = board[0]
        cy = board[1]
        side = board[2]
        press = board[3]
        # BoardFrame.to_base
        x = cx + (scalar(0.5) - t[1]) * side
        y = cy - (t[0] - scalar(0.5)) * side
        z = -t[2] * press
        # inverse_kinematics
        j1 = wp.atan2(y, x)
        r = wp.sqrt(x * x + y * y) - tool
        h = z + brush - shoulder
        dist2 = r * r + h * h
        c3 = (dist2 - l2 * l2 - l3 * l3) / (scalar(2.0) * l2 * l3)
        in_reach = c3 >= scalar(-1.0) and c3 <= scalar(1.0) and r > scalar(0.0)
        j3 = -wp.acos(wp.clamp(c3, scalar(-1.0), scalar(1.0)))
        j2 = wp.atan2(h, r) - wp.atan2(l3 * wp.sin(j3), l2 + l3 * wp.cos(j3))
        within = (
            j1 >= limits[0]
            and j1 <= limits[1]
            and j2 >= limits[2]
            and j2 <= limits[3]
            and j3 >= limits[4]
            and j3 <= limits[5]
        )
        bad[b, s] = wp.where(in_reach and within, 0, 1)
        # clamp_joints (a reachable configuration is unchanged)
        q1 = wp.max(wp.min(j1, limits[1]), limits[0])
        q2 = wp.max(wp.min(j2, limits[3]), limits[2])
        q3 = wp.max(wp.min(j3, limits[5]), limits[4])
        # forward kinematics (envs.kernels.fk)
        reach = l2 * wp.cos(q2) + l3 * wp.cos(q2 + q3) + tool
        height = shoulder + l2 * wp.sin(q2) + l3 * wp.sin(q2 + q3) - brush
        px = reach * wp.cos(q1)
        py = reach * wp.sin(q1)
        # BoardFrame.from_base
        tips[b, s] = vec3(scalar(0.5) - (py - cy) / side, scalar(0.5) - (px - cx) / side, -height / press)

    return arm_path
