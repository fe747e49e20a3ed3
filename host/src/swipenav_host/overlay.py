# SPDX-License-Identifier: MIT
"""The preview picture: the camera frame with the binary mask tinted in, the
blobs, the tracks (the pen's in yellow) and the latest swipes and w_o."""

from __future__ import annotations

import os
import sys
from collections import deque

import cv2
import numpy as np

from .detection import Candidate, PenDetector
from .swipe import RIGHT, SwipeClassifier, SwipeEvent


class Overlay:
    def __init__(self, show_seconds: float = 1.0) -> None:
        self.recent: deque[SwipeEvent] = deque(maxlen=8)
        self.show_seconds = show_seconds

    def add(self, ev: SwipeEvent) -> None:
        self.recent.append(ev)

    def draw(self, frame: np.ndarray, t: float, detector: PenDetector, candidates: list[Candidate],
             classifier: SwipeClassifier, w_o: float, applied: float | None, link: str,
             steer_text: str | None = None) -> np.ndarray:
        """steer_text replaces the w_o part of the status line (auto mode:
        the clearance target and the robot's own w_o)."""
        img = frame.copy()
        h, w = img.shape[:2]
        if detector.mask is not None:
            m = cv2.resize(detector.mask, (w, h), interpolation=cv2.INTER_NEAREST)
            tint = np.zeros_like(img)
            tint[:, :, 2] = m  # mask in red
            img = cv2.addWeighted(img, 1.0, tint, 0.6, 0.0)
        for c in candidates:
            x, y, bw, bh = c.bbox
            cv2.rectangle(img, (x, y), (x + bw, y + bh), (255, 128, 0), 1)
        pen = classifier.pen()
        for tr in classifier.tracks:
            pts = np.array([(int(p[2]), int(p[3])) for p in tr.history], np.int32)
            colour = (0, 255, 255) if tr is pen else (160, 160, 160)
            if len(pts) > 1:
                cv2.polylines(img, [pts], False, colour, 2 if tr is pen else 1)
            if len(pts):
                cv2.circle(img, tuple(int(v) for v in pts[-1]), 8 if tr is pen else 4, colour, 2)
        for ev in self.recent:
            age = t - ev.t
            if ev.suppressed or age > self.show_seconds or age < 0:
                continue
            text = "RIGHT >>" if ev.direction == RIGHT else "<< LEFT"
            cv2.putText(img, text, (w // 2 - 90, h // 6), cv2.FONT_HERSHEY_SIMPLEX, 1.4, (0, 255, 0), 3)
            x0 = int(ev.x - ev.dx)
            cv2.arrowedLine(img, (x0, int(ev.y)), (int(ev.x), int(ev.y)), (0, 255, 0), 3, tipLength=0.2)
        applied_txt = "?" if applied is None else f"{applied:.3f}"
        steer = steer_text or f"w_o {w_o:.3f} (robot {applied_txt})"
        cv2.putText(img, f"{steer}  CAN {link}  t={t:.2f}s",
                    (8, h - 10), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (255, 255, 255), 1, cv2.LINE_AA)
        return img


def display_available() -> tuple[bool, str]:
    """(True, "") when a window can be shown; else (False, why)."""
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        return False, "no display (DISPLAY / WAYLAND_DISPLAY not set)"
    try:
        cv2.namedWindow("swipenav preview", cv2.WINDOW_NORMAL)
    except cv2.error:
        return False, ("this OpenCV has no GUI (opencv-python-headless); use --console [HOST:]PORT and a browser "
                      "instead, or install opencv-python for --preview")
    return True, ""
