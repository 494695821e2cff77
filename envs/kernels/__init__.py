"""Warp kernels of the simulated robot: forward kinematics and the brush-ink rasteriser."""
