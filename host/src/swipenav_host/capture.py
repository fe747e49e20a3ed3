"""Frame sources: a camera (index or device path) that survives being missing
or unplugged, and a video file for replays.

Both use cv2.VideoCapture. A video file is checked before the run (it exists,
is not empty and yields a first frame), so a bad --video is a one-line error.
A camera that is missing or stops delivering frames is reopened with a
doubling backoff; while it is gone no frame arrives and so the daemon sends
no heartbeat: the robot falls back on its heartbeat timeout.
"""

from __future__ import annotations

import logging
import os
import time
from pathlib import Path
from typing import Any, Callable, Optional, Protocol

import cv2
import numpy as np

log = logging.getLogger(__name__)


class VideoError(Exception):
    """A video file that cannot be read (one-line message)."""


class CameraUnavailable(Exception):
    """The camera could not be (re)opened within the allowed retries."""


class Capture(Protocol):  # what cv2.VideoCapture offers and we use
    def isOpened(self) -> bool: ...
    def read(self) -> tuple[bool, Any]: ...
    def release(self) -> None: ...
    def get(self, prop: int) -> float: ...
    def set(self, prop: int, value: float) -> bool: ...


class VideoFileSource:
    """Frames of a video file; frame time = index / fps of the file."""

    def __init__(self, path: str | os.PathLike[str]) -> None:
        p = Path(path)
        expected = "expected a video file that OpenCV can decode, e.g. MJPG .avi or .mp4"
        if not p.exists():
            raise VideoError(f"--video {p}: no such file ({expected})")
        if p.is_dir():
            raise VideoError(f"--video {p}: is a directory ({expected})")
        if p.stat().st_size == 0:
            raise VideoError(f"--video {p}: zero-length file ({expected})")
        cap = cv2.VideoCapture(str(p))
        if not cap.isOpened():
            raise VideoError(f"--video {p}: cannot open ({expected})")
        ok, frame = cap.read()
        if not ok or frame is None or frame.size == 0:
            cap.release()
            raise VideoError(f"--video {p}: no decodable frame ({expected})")
        self.path = p
        self._cap = cap
        self._first: Optional[np.ndarray] = frame
        fps = cap.get(cv2.CAP_PROP_FPS)
        self.fps = float(fps) if fps and 1.0 <= fps <= 1000.0 else 30.0
        self.width, self.height = frame.shape[1], frame.shape[0]
        self.index = -1
        self.is_live = False

    def read(self) -> Optional[np.ndarray]:
        """The next frame, or None at the end of the file."""
        if self._first is not None:
            frame, self._first = self._first, None
        else:
            ok, frame = self._cap.read()
            if not ok or frame is None:
                return None
        self.index += 1
        return frame

    def frame_time(self) -> float:
        return self.index / self.fps

    def close(self) -> None:
        self._cap.release()


def _camera_arg(spec: str) -> int | str:
    s = str(spec).strip()
    return int(s) if s.lstrip("-").isdigit() else s


class CameraSource:
    """A live camera. read() blocks until a frame arrives, reopening the
    camera with backoff when it is missing or lost; it raises
    CameraUnavailable after `retries` failed attempts in a row (0: never)."""

    def __init__(self, spec: str, *, width: int = 0, height: int = 0, fps: float = 0.0,
                 retries: int = 0, retry_initial: float = 0.5, retry_max: float = 5.0,
                 opener: Callable[[int | str], Capture] | None = None,
                 sleep: Callable[[float], None] = time.sleep,
                 stop: Callable[[], bool] = lambda: False) -> None:
        self.spec = spec
        self._arg = _camera_arg(spec)
        self._req = (width, height, fps)
        self.retries = retries
        self.retry_initial = retry_initial
        self.retry_max = retry_max
        self._opener = opener or (lambda a: cv2.VideoCapture(a))
        self._sleep = sleep
        self._stop = stop
        self._cap: Optional[Capture] = None
        self.fps = fps or 30.0
        self.width = width
        self.height = height
        self.index = -1
        self.is_live = True
        self._t0 = time.monotonic()
        self._t = 0.0
        self.outages = 0
        self.on_outage: Callable[[str], None] = lambda msg: None

    def _open(self) -> bool:
        try:
            cap = self._opener(self._arg)
        except Exception as exc:  # cv2 raises cv2.error for odd specs
            log.debug("opening camera %s: %s", self.spec, exc)
            return False
        if not cap.isOpened():
            cap.release()
            return False
        w, h, fps = self._req
        if w:
            cap.set(cv2.CAP_PROP_FRAME_WIDTH, w)
        if h:
            cap.set(cv2.CAP_PROP_FRAME_HEIGHT, h)
        if fps:
            cap.set(cv2.CAP_PROP_FPS, fps)
        got = cap.get(cv2.CAP_PROP_FPS)
        if got and 1.0 <= got <= 1000.0:
            self.fps = float(got)
        self._cap = cap
        return True

    def _reopen(self, why: str) -> None:
        delay = self.retry_initial
        attempt = 0
        while not self._stop():
            attempt += 1
            if self._open():
                if attempt > 1 or self.outages:
                    log.warning("camera %s: back (attempt %d)", self.spec, attempt)
                return
            if self.retries and attempt >= self.retries:
                raise CameraUnavailable(
                    f"camera {self.spec}: {why}; gave up after {attempt} attempt(s) "
                    f"(expected a camera index such as 0 or a device path such as /dev/video0)"
                )
            left = f"{self.retries - attempt} left" if self.retries else "retrying forever"
            msg = f"camera {self.spec}: {why}; retry in {delay:.2g} s ({left})"
            log.warning("%s", msg)
            self.on_outage(msg)
            self._sleep(delay)
            delay = min(delay * 2.0, self.retry_max)
        raise CameraUnavailable(f"camera {self.spec}: stopped while waiting for it")

    def read(self) -> Optional[np.ndarray]:
        while True:
            if self._cap is None:
                self._reopen("cannot open it (missing, busy or no permission)" if self.index < 0
                             else "lost (unplugged?)")
            assert self._cap is not None
            ok, frame = self._cap.read()
            if ok and frame is not None and frame.size:
                self.index += 1
                self._t = time.monotonic() - self._t0
                self.width, self.height = frame.shape[1], frame.shape[0]
                return frame
            self.outages += 1
            log.warning("camera %s: no frame (unplugged?): reopening", self.spec)
            self.on_outage(f"camera {self.spec}: no frame (unplugged?)")
            self._cap.release()
            self._cap = None

    def frame_time(self) -> float:
        return self._t

    def close(self) -> None:
        if self._cap is not None:
            self._cap.release()
            self._cap = None
