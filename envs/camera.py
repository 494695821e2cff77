"""The simulated camera and its OpenCV preprocessing (paper, section 3.4).

The board is rendered at a higher resolution than the networks see, with a blank margin round the
writing area.  Optionally the board is projected into a 1920x1080 camera frame through a homography,
with uneven light and sensor noise.  Preprocessing then does what the paper's camera module does:
take the fixed writing area out of the frame (a known quadrilateral, rectified), binarise, and scale
to the discriminator's input size.
"""

from __future__ import annotations

import cv2
import numpy as np
import torch

from envs.config import CameraConfig
from envs.preprocess import resize_binary


class Camera:
    def __init__(self, config: CameraConfig | None = None, seed: int = 0):
        self.config = config or CameraConfig()
        self.rng = np.random.default_rng(seed)
        c = self.config
        r = c.board_resolution
        self.margin_px = int(round(c.board_margin * r))
        self.board_px = r + 2 * self.margin_px
        m, n = self.margin_px, self.margin_px + r
        area_in_board = np.float32([[m, m], [n, m], [n, n], [m, n]])
        corners = np.float32(c.area_corners)
        self.board_to_frame = cv2.getPerspectiveTransform(area_in_board, corners)
        self.frame_to_area = cv2.getPerspectiveTransform(corners, np.float32([[0, 0], [r, 0], [r, r], [0, r]]))
        w, h = c.frame_size
        xs = np.linspace(0.0, 1.0, w, dtype=np.float32)
        ys = np.linspace(0.0, 1.0, h, dtype=np.float32)
        self.light = 1.0 - c.light_gradient * (0.6 * xs[None, :] + 0.4 * ys[:, None])

    def board_uv(self, uv: torch.Tensor) -> torch.Tensor:
        """Writing-area coordinates -> coordinates of the whole board render (the area plus margin)."""
        s = self.board_px / self.config.board_resolution
        return (uv + self.config.board_margin) / s

    def frame(self, board_ink: np.ndarray) -> np.ndarray:
        """(board_px, board_px) ink in [0, 1] -> one grey camera frame, uint8."""
        c = self.config
        board = (c.paper - (c.paper - c.ink) * board_ink).astype(np.float32)
        w, h = c.frame_size
        frame = cv2.warpPerspective(
            board, self.board_to_frame, (w, h), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0.5
        )
        frame = frame * self.light + self.rng.normal(0.0, c.noise_std, frame.shape).astype(np.float32)
        return np.clip(frame * 255.0 + 0.5, 0, 255).astype(np.uint8)

    def preprocess(self, image: np.ndarray, size: int) -> np.ndarray:
        """Frame (or plain board image) -> (size, size) float32 in {0, 1}: crop the area, binarise, resize."""
        c = self.config
        r = c.board_resolution
        if c.project:
            area = cv2.warpPerspective(image, self.frame_to_area, (r, r), flags=cv2.INTER_LINEAR)
            light = cv2.warpPerspective(self.light, self.frame_to_area, (r, r), flags=cv2.INTER_LINEAR)
            # the camera is calibrated: compare against the known paper/ink levels under this light
            level = (c.threshold * light * 255.0).astype(np.float32)
            ink = (area.astype(np.float32) < level).astype(np.uint8)
        else:
            m = self.margin_px
            area = image[m : m + r, m : m + r]
            ink = (area.astype(np.float32) < c.threshold * 255.0).astype(np.uint8)
        return resize_binary(ink, size)

    def capture(self, board_ink: torch.Tensor, size: int) -> torch.Tensor:
        """(B, board_px, board_px) rendered ink -> (B, size, size) preprocessed images on the same device."""
        c = self.config
        out = np.empty((board_ink.shape[0], size, size), np.float32)
        for i, ink in enumerate(board_ink.detach().cpu().numpy()):
            if c.project:
                image = self.frame(ink)
            else:
                image = np.clip((c.paper - (c.paper - c.ink) * ink) * 255.0 + 0.5, 0, 255).astype(np.uint8)
            out[i] = self.preprocess(image, size)
        return torch.from_numpy(out).to(board_ink.device)
