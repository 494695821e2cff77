"""One sub-iteration of Zhang-Suen thinning as a Warp kernel over (batch, row, column).

Each ink pixel reads its eight neighbours into one byte (bit i is P(i + 2): N, NE, E, SE, S, SW, W, NW;
outside the image is paper), looks the byte up in the sub-iteration's removal table, and is written to
``out`` as ink or paper; ``changed[b]`` is set where image b lost a pixel.  One launch a sub-iteration
instead of some twenty tensor operations: a fixed-count thinning on a GPU is 2 launches an iteration.
"""

import functools

import warp as wp


@wp.func
def _ink(img: wp.array3d(dtype=wp.uint8), b: int, y: int, x: int) -> int:
    if y < 0 or x < 0 or y >= img.shape[1] or x >= img.shape[2]:
        return 0
    if img[b, y, x] != wp.uint8(0):
        return 1
    return 0


@functools.cache
def thinning_kernel():
    @wp.kernel(module="unique")
    def zhang_suen_pass(
        img: wp.array3d(dtype=wp.uint8),  # (B, H, W) {0, 1}
        removes: wp.array2d(dtype=wp.uint8),  # (2, 256): 1 where the sub-iteration removes a pixel of that byte
        sub: int,  # 0: the first sub-iteration, 1: the second
        out: wp.array3d(dtype=wp.uint8),  # (B, H, W) {0, 1}
        changed: wp.array(dtype=wp.int32),  # (B,) set to 1 where a pixel of the image was removed
    ):
        b, y, x = wp.tid()
        keep = img[b, y, x]
        if keep != wp.uint8(0):
            code = _ink(img, b, y - 1, x)
            code += 2 * _ink(img, b, y - 1, x + 1)
            code += 4 * _ink(img, b, y, x + 1)
            code += 8 * _ink(img, b, y + 1, x + 1)
            code += 16 * _ink(img, b, y + 1, x)
            code += 32 * _ink(img, b, y + 1, x - 1)
            code += 64 * _ink(img, b, y, x - 1)
            code += 128 * _ink(img, b, y - 1, x - 1)
            if removes[sub, code] != wp.uint8(0):
                keep = wp.uint8(0)
                changed[b] = 1  # every writer writes the same value
        out[b, y, x] = keep

    return zhang_suen_pass
