# SPDX-License-Identifier: MIT
"""Light-pen detection, paper section 2.2: binarise the camera frame, clean it
with morphological opening and closing, and extract the lit objects.

The binarisation is done at full resolution (so a small, distant pen is not
averaged away) and the binary mask is then max-pooled by 2 until it is at most
``work_width`` wide: the morphology and blob extraction work on the smaller
mask. In "brightness" mode a pixel is lit when any colour channel reaches
v_min, i.e. the HSV value V = max(B, G, R) >= v_min: that is computed without
an HSV conversion by thresholding the three channels and converting the
binary image to grey (any channel at 255 gives a grey level > 0).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from .config import DetectorConfig


@dataclass(frozen=True)
class Candidate:
    """One lit blob, in full-resolution pixel coordinates."""

    x: float
    y: float
    area: float  # full-resolution pixels (working pixels times scale^2)
    bbox: tuple[int, int, int, int]  # x, y, w, h, full resolution
    fill: float  # blob pixels / bounding-box pixels

    @property
    def diameter(self) -> float:
        """Equivalent-circle diameter in pixels."""
        return math.sqrt(4.0 * self.area / math.pi)


class PenDetector:
    """Frame -> lit-blob candidates. One instance per video stream (it keeps
    its kernels and the last mask for the preview)."""

    def __init__(self, cfg: DetectorConfig) -> None:
        self.cfg = cfg
        self._open = np.ones((cfg.open_kernel, cfg.open_kernel), np.uint8) if cfg.open_kernel > 1 else None
        self._close = np.ones((cfg.close_kernel, cfg.close_kernel), np.uint8) if cfg.close_kernel > 1 else None
        self._hsv_wraps = cfg.hue_min > cfg.hue_max
        self.mask: np.ndarray | None = None  # last cleaned mask (working resolution)
        self.scale = 1  # full-resolution pixels per working pixel, last frame
        self.peak_min = cfg.peak_min or max(cfg.v_min, min(cfg.v_min + 20, 250))

    def pooling_levels(self, width: int) -> int:
        levels = 0
        while (width >> levels) > self.cfg.work_width:
            levels += 1
        return levels

    def binarise(self, frame: np.ndarray) -> np.ndarray:
        """The binary mask (0/255) at working resolution, before morphology."""
        if frame.ndim != 3 or frame.shape[2] != 3 or frame.dtype != np.uint8:
            raise ValueError(f"expected an 8-bit BGR frame (H, W, 3), got shape {frame.shape} {frame.dtype}")
        h, w = frame.shape[:2]
        levels = self.pooling_levels(w)
        self.scale = 1 << levels
        cfg = self.cfg
        if cfg.mode == "brightness":
            lit = cv2.threshold(frame, cfg.v_min - 1, 255, cv2.THRESH_BINARY)[1]
            mask = cv2.cvtColor(lit, cv2.COLOR_BGR2GRAY)
            for _ in range(levels):
                h, w = h // 2, w // 2
                mask = cv2.resize(mask, (w, h), interpolation=cv2.INTER_AREA)
            # any lit pixel (grey > 0) of a pooled block makes the block lit
            return cv2.threshold(mask, 0, 255, cv2.THRESH_BINARY)[1]
        # HSV mode: average down first (hue of a blob, not of single pixels)
        small = frame
        for _ in range(levels):
            h, w = h // 2, w // 2
            small = cv2.resize(small, (w, h), interpolation=cv2.INTER_AREA)
        hsv = cv2.cvtColor(small, cv2.COLOR_BGR2HSV)
        if not self._hsv_wraps:
            return cv2.inRange(hsv, (cfg.hue_min, cfg.sat_min, cfg.v_min), (cfg.hue_max, 255, 255))
        a = cv2.inRange(hsv, (cfg.hue_min, cfg.sat_min, cfg.v_min), (179, 255, 255))
        b = cv2.inRange(hsv, (0, cfg.sat_min, cfg.v_min), (cfg.hue_max, 255, 255))
        return cv2.bitwise_or(a, b)

    def clean(self, mask: np.ndarray) -> np.ndarray:
        """Morphological opening (drop specks) then closing (fill gaps)."""
        if self._open is not None:
            mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, self._open)
        if self._close is not None:
            mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, self._close)
        return mask

    def process(self, frame: np.ndarray) -> list[Candidate]:
        """Lit blobs that could be the pen, largest first, at most max_candidates."""
        mask = self.clean(self.binarise(frame))
        self.mask = mask
        full_w = frame.shape[1]
        s = self.scale
        cfg = self.cfg
        if cv2.countNonZero(mask) == 0:
            return []
        contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        min_d_px = cfg.min_diameter * full_w / s
        max_d_px = cfg.max_diameter * full_w / s
        min_area = math.pi / 4.0 * min_d_px * min_d_px
        max_area = math.pi / 4.0 * max_d_px * max_d_px
        found: list[Candidate] = []
        for c in contours:
            x, y, bw, bh = cv2.boundingRect(c)
            box = bw * bh
            if box < min_area:
                continue
            # a blob no larger than max_diameter fits in a box of at most
            # max_area / min_fill pixels: skip big regions without moments
            if box * cfg.min_fill > max_area:
                continue
            roi = mask[y:y + bh, x:x + bw]
            m = cv2.moments(roi, binaryImage=True)
            area = m["m00"]
            if area < min_area or area > max_area or area == 0:
                continue
            fill = area / box
            if fill < cfg.min_fill:
                # a diagonal motion streak fills little of its upright box:
                # measure it against its rotated bounding rectangle
                (_, _), (rw, rh), _ = cv2.minAreaRect(c)
                fill = area / max(rw * rh, 1.0)
                if fill < cfg.min_fill:
                    continue
            if frame[y * s:(y + bh) * s, x * s:(x + bw) * s].max() < self.peak_min:
                continue  # only just over v_min: lit surroundings, not the pen's core
            cx = x + m["m10"] / area
            cy = y + m["m01"] / area
            # centre of working pixel (i + 0.5) maps to full-res s*(i + 0.5) - 0.5
            found.append(Candidate(
                x=s * cx - 0.5, y=s * cy - 0.5, area=area * s * s,
                bbox=(x * s, y * s, bw * s, bh * s), fill=fill,
            ))
        found.sort(key=lambda k: k.area, reverse=True)
        return found[: cfg.max_candidates]


class NaiveDetector:
    """The textbook pipeline, for the benchmark only: full-frame HSV
    conversion, inRange, opening and closing at full resolution, contours and
    moments. Same output as PenDetector."""

    def __init__(self, cfg: DetectorConfig) -> None:
        self.cfg = cfg
        k_open = max(cfg.open_kernel, 3)
        k_close = max(cfg.close_kernel, 3)
        self._open = np.ones((k_open, k_open), np.uint8)
        self._close = np.ones((k_close, k_close), np.uint8)

    def process(self, frame: np.ndarray) -> list[Candidate]:
        cfg = self.cfg
        hsv = cv2.cvtColor(frame, cv2.COLOR_BGR2HSV)
        mask = cv2.inRange(hsv, (0, 0, cfg.v_min), (179, 255, 255))
        mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, self._open)
        mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, self._close)
        contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        w = frame.shape[1]
        min_area = math.pi / 4.0 * (cfg.min_diameter * w) ** 2
        max_area = math.pi / 4.0 * (cfg.max_diameter * w) ** 2
        found: list[Candidate] = []
        for c in contours:
            x, y, bw, bh = cv2.boundingRect(c)
            m = cv2.moments(mask[y:y + bh, x:x + bw], binaryImage=True)
            area = m["m00"]
            if not (min_area <= area <= max_area) or area == 0:
                continue
            fill = area / (bw * bh)
            if fill < cfg.min_fill:
                continue
            found.append(Candidate(x + m["m10"] / area, y + m["m01"] / area, area, (x, y, bw, bh), fill))
        found.sort(key=lambda k: k.area, reverse=True)
        return found[: cfg.max_candidates]
