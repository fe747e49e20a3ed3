# SPDX-License-Identifier: MIT
"""Frame sources: a camera (index or device path) that survives being missing
or unplugged, and a video file for replays.

Both use cv2.VideoCapture; on Linux a camera index or /dev path opens through
OpenCV's V4L2 back end (cv2.CAP_V4L2). A video file is checked before the run
(it exists, is not empty and yields a first frame), so a bad --video is a
one-line error.

A camera is read in a thread of its own, so that a camera that is slow, gone
or being reopened never holds up the caller: while read() waits for the next
frame it calls `idle()` every 20 ms (the daemon services its CAN link there,
so its heartbeat goes on while the camera is unplugged). A camera that is
missing or stops delivering frames is reported (log line and on_outage) and
reopened with a doubling backoff, and reported again when it is back.

A requested mode (size, frame rate, pixel format) is checked against what
the driver reports after opening; with require_mode a camera that cannot do
it is an error at start (CameraModeError) and a failed attempt when it comes
back after an unplug (a re-probed device may not be set up yet).
"""

from __future__ import annotations

import logging
import math
import os
import queue
import re
import sys
import threading
import time
from dataclasses import dataclass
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


class CameraModeError(CameraUnavailable):
    """The camera opened but delivers another size, rate or pixel format than
    the one required."""


@dataclass(frozen=True)
class CameraMode:
    """A capture mode asked of a camera: WIDTHxHEIGHT@FPS."""

    width: int
    height: int
    fps: float

    @classmethod
    def parse(cls, text: str) -> "CameraMode":
        m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*@\s*(\d+(?:\.\d*)?)\s*", text)
        if not m:
            raise ValueError(f"{text!r}: expected WIDTHxHEIGHT@FPS, e.g. 640x480@30")
        w, h, fps = int(m.group(1)), int(m.group(2)), float(m.group(3))
        if not (16 <= w <= 7680 and 16 <= h <= 4320):
            raise ValueError(f"{text!r}: width and height must be 16..7680 and 16..4320 pixels")
        if not 1.0 <= fps <= 1000.0:
            raise ValueError(f"{text!r}: the frame rate must be 1..1000 frames per second")
        return cls(w, h, fps)

    def __str__(self) -> str:
        return f"{self.width}x{self.height}@{self.fps:g}"


def parse_fourcc(text: str) -> str:
    """A V4L2/OpenCV pixel format code such as YUYV or MJPG (1-4 characters,
    case kept, padded with spaces)."""
    if not re.fullmatch(r"[A-Za-z0-9_ ]{1,4}", text or "") or not text.strip():
        raise ValueError(f"{text!r}: expected a pixel format code of 1-4 letters or digits, e.g. YUYV or MJPG")
    return text.ljust(4)


def fourcc_name(value: float) -> str:
    """CAP_PROP_FOURCC's number as text ('?' when it is no printable code)."""
    try:
        b = int(value).to_bytes(4, "little")
    except (OverflowError, ValueError):
        return "?"
    return b.decode("ascii") if all(32 <= c < 127 for c in b) else "?"


def _default_opener(arg: int | str) -> Capture:
    # V4L2 explicitly on Linux: OpenCV would otherwise try FFmpeg first on a
    # /dev path. Elsewhere (a laptop's AVFoundation, MSMF) OpenCV picks.
    linux_device = sys.platform.startswith("linux") and (isinstance(arg, int) or str(arg).startswith("/dev/"))
    return cv2.VideoCapture(arg, cv2.CAP_V4L2 if linux_device else cv2.CAP_ANY)


_END = object()  # the reader thread has ended (stopped, or gave up: see _error)


class CameraSource:
    """A live camera. read() blocks until a frame arrives (calling idle()
    meanwhile), reopening the camera with backoff when it is missing or lost;
    it raises CameraUnavailable after `retries` failed attempts in a row (0:
    never), CameraModeError when require_mode and the camera opens in another
    mode at start, and returns None once stop() is true."""

    IDLE_PERIOD = 0.02  # s between idle() calls while no frame comes
    RATE_WINDOW = 2.0  # s of frames after each open over which the rate is measured

    def __init__(self, spec: str, *, width: int = 0, height: int = 0, fps: float = 0.0, fourcc: str = "",
                 require_mode: bool = False, fps_tolerance: float = 0.02,
                 retries: int = 0, retry_initial: float = 0.5, retry_max: float = 5.0,
                 opener: Callable[[int | str], Capture] | None = None,
                 sleep: Callable[[float], None] = time.sleep,
                 stop: Callable[[], bool] = lambda: False) -> None:
        self.spec = spec
        self._arg = _camera_arg(spec)
        self._req = (width, height, fps)
        self.fourcc = fourcc.ljust(4) if fourcc else ""
        self.require_mode = require_mode
        self.fps_tolerance = fps_tolerance
        self.retries = retries
        self.retry_initial = retry_initial
        self.retry_max = retry_max
        self._opener = opener or _default_opener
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
        self.opens = 0
        self.mode_text = ""  # what the driver reported at the last open
        self.measured_fps: Optional[float] = None  # frames/s over RATE_WINDOW after the last open
        self.on_outage: Callable[[str], None] = lambda msg: None
        self.idle: Callable[[], None] = lambda: None
        self._frames: "queue.Queue[Any]" = queue.Queue(maxsize=2)
        self._halt = threading.Event()
        self._error: Optional[BaseException] = None
        self._thread: Optional[threading.Thread] = None

    # ------------------------------------------------------------ reader thread
    def _stopping(self) -> bool:
        return self._halt.is_set() or self._stop()

    def _pause(self, delay: float) -> None:
        # in slices, so that close() and stop() end a long backoff at once
        n = max(1, math.ceil(delay / 0.1))
        for _ in range(n):
            if self._stopping():
                return
            self._sleep(delay / n)

    def _mode_problem(self, cap: Capture) -> Optional[str]:
        """None when the camera delivers what was asked (or nothing is required)."""
        w, h, fps = self._req
        got_w, got_h = int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)), int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT))
        got_fps = float(cap.get(cv2.CAP_PROP_FPS) or 0.0)
        got_fourcc = fourcc_name(cap.get(cv2.CAP_PROP_FOURCC))
        backend = ""
        try:
            backend = f" via {cap.getBackendName()}"  # type: ignore[attr-defined]
        except (AttributeError, cv2.error):
            pass
        self.mode_text = f"{got_w}x{got_h} {got_fourcc.strip() or '?'} at {got_fps:.4g} frames/s{backend}"
        if not self.require_mode:
            return None
        wrong = []
        if (w and got_w != w) or (h and got_h != h):
            wrong.append(f"size {got_w}x{got_h}")
        if fps and abs(got_fps - fps) > self.fps_tolerance * fps:
            wrong.append(f"rate {got_fps:.4g} frames/s")
        if self.fourcc and got_fourcc != self.fourcc:
            wrong.append(f"pixel format {got_fourcc.strip() or '?'}")
        if not wrong:
            return None
        asked = f"{w}x{h}@{fps:g}" + (f" {self.fourcc.strip()}" if self.fourcc else "")
        return (f"delivers {', '.join(wrong)}, not the {asked} asked for ({self.mode_text}); "
                f"the modes it has: v4l2-ctl -d {self.spec} --list-formats-ext")

    def _open(self) -> bool:
        os.environ.setdefault("OPENCV_VIDEOIO_V4L_SELECT_TIMEOUT", "2")  # a hung read fails in 2 s, not 10
        try:
            cap = self._opener(self._arg)
        except Exception as exc:  # cv2 raises cv2.error for odd specs
            log.debug("opening camera %s: %s", self.spec, exc)
            return False
        if not cap.isOpened():
            cap.release()
            return False
        w, h, fps = self._req
        if self.fourcc:
            cap.set(cv2.CAP_PROP_FOURCC, cv2.VideoWriter_fourcc(*self.fourcc))
        if w:
            cap.set(cv2.CAP_PROP_FRAME_WIDTH, w)
        if h:
            cap.set(cv2.CAP_PROP_FRAME_HEIGHT, h)
        if fps:
            cap.set(cv2.CAP_PROP_FPS, fps)
        problem = self._mode_problem(cap)
        if problem is not None:
            cap.release()
            if self.opens == 0:
                raise CameraModeError(f"camera {self.spec}: {problem}")
            log.warning("camera %s: back but %s", self.spec, problem)
            return False
        got = cap.get(cv2.CAP_PROP_FPS)
        if got and 1.0 <= got <= 1000.0:
            self.fps = float(got)
        self._cap = cap
        self.opens += 1
        self.measured_fps = None
        log.info("camera %s: opened, %s", self.spec, self.mode_text)
        return True

    def _reopen(self, why: str) -> bool:
        """True when the camera is open again, False when stopped."""
        delay = self.retry_initial
        attempt = 0
        while not self._stopping():
            attempt += 1
            if self._open():
                if attempt > 1 or self.outages:
                    msg = f"camera {self.spec}: back after {attempt} attempt(s), {self.mode_text}"
                    log.warning("%s", msg)
                    self.on_outage(msg)
                return True
            if self.retries and attempt >= self.retries:
                raise CameraUnavailable(
                    f"camera {self.spec}: {why}; gave up after {attempt} attempt(s) "
                    f"(expected a camera index such as 0 or a device path such as /dev/video0)"
                )
            left = f"{self.retries - attempt} left" if self.retries else "retrying forever"
            msg = f"camera {self.spec}: {why}; retry in {delay:.2g} s ({left})"
            log.warning("%s", msg)
            self.on_outage(msg)
            self._pause(delay)
            delay = min(delay * 2.0, self.retry_max)
        return False

    def _deliver(self, item: Any) -> bool:
        while not self._halt.is_set():
            try:
                self._frames.put(item, timeout=0.1)
                return True
            except queue.Full:  # the caller is busy: let the driver's own buffers take the wait
                continue
        return False

    def _run(self) -> None:
        rate_t0, rate_n = 0.0, 0
        try:
            while not self._stopping():
                if self._cap is None:
                    why = ("cannot open it (missing, busy or no permission)" if self.opens == 0
                           else "lost (unplugged?)")
                    if not self._reopen(why):
                        break
                    rate_t0, rate_n = 0.0, 0
                assert self._cap is not None
                ok, frame = self._cap.read()
                if ok and frame is not None and frame.size:
                    t = time.monotonic()
                    if rate_n == 0:
                        rate_t0 = t
                    rate_n += 1
                    if self.measured_fps is None and t - rate_t0 >= self.RATE_WINDOW and rate_n > 2:
                        self.measured_fps = (rate_n - 1) / (t - rate_t0)
                        log.info("camera %s: %.2f frames/s measured over %d frames (the driver says %.4g)",
                                 self.spec, self.measured_fps, rate_n, self.fps)
                    if not self._deliver((frame, t)):
                        break
                    continue
                self.outages += 1
                msg = f"camera {self.spec}: lost (no frame; unplugged?): reopening"
                log.warning("%s", msg)
                self.on_outage(msg)
                self._cap.release()
                self._cap = None
        except BaseException as exc:  # handed to read() in the caller's thread
            self._error = exc
        finally:
            if self._cap is not None:
                self._cap.release()
                self._cap = None
            self._deliver(_END)

    # ------------------------------------------------------------ caller's side
    def read(self) -> Optional[np.ndarray]:
        if self._thread is None:
            self._thread = threading.Thread(target=self._run, name=f"camera {self.spec}", daemon=True)
            self._thread.start()
        while True:
            try:
                item = self._frames.get(timeout=self.IDLE_PERIOD)
            except queue.Empty:
                self.idle()
                continue
            if item is _END:
                self._frames.put(_END)  # later reads end too
                if self._error is not None:
                    raise self._error
                return None
            frame, t = item
            self.index += 1
            self._t = t - self._t0
            self.width, self.height = frame.shape[1], frame.shape[0]
            return frame

    def frame_time(self) -> float:
        return self._t

    def close(self) -> None:
        self._halt.set()
        if self._thread is not None:
            try:
                while True:  # unblock a reader waiting to hand over a frame
                    self._frames.get_nowait()
            except queue.Empty:
                pass
            self._thread.join(3.0)
        elif self._cap is not None:
            self._cap.release()
            self._cap = None


def camera_mode_type(text: str) -> CameraMode:
    """argparse type of --camera-mode."""
    import argparse

    try:
        return CameraMode.parse(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def fourcc_type(text: str) -> str:
    """argparse type of --camera-fourcc."""
    import argparse

    try:
        return parse_fourcc(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
