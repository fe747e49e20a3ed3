# SPDX-License-Identifier: MIT
"""CameraSource on test doubles of cv2.VideoCapture: the requested mode is
checked (an error at start, a failed attempt after an unplug), the reader
thread keeps idle() going while no frame comes, --camera-mode and
--camera-fourcc parse or fail with one line and status 2."""

from __future__ import annotations

import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest

from swipenav_host.capture import CameraMode, CameraModeError, CameraSource, fourcc_name, parse_fourcc


class ModeCapture:
    """A camera that takes what it is asked only within its own modes."""

    def __init__(self, sizes: list[tuple[int, int]], fps: float, fourccs: list[str], frames: int = 1000,
                 period: float = 0.0) -> None:
        self.sizes, self.rates, self.fourccs = sizes, fps, fourccs
        self.size, self.fourcc = sizes[0], fourccs[0]
        self.left = frames
        self.period = period
        self.released = False

    def isOpened(self) -> bool:
        return True

    def set(self, prop: int, value: float) -> bool:
        if prop == cv2.CAP_PROP_FOURCC:
            code = fourcc_name(value)
            if code in self.fourccs:
                self.fourcc = code
                return True
            return False
        if prop == cv2.CAP_PROP_FRAME_WIDTH:
            fits = [s for s in self.sizes if s[0] == int(value)]
            self.size = fits[0] if fits else self.size
        if prop == cv2.CAP_PROP_FRAME_HEIGHT:
            fits = [s for s in self.sizes if s[0] == self.size[0] and s[1] == int(value)]
            self.size = fits[0] if fits else self.size
        return True

    def get(self, prop: int) -> float:
        if prop == cv2.CAP_PROP_FRAME_WIDTH:
            return float(self.size[0])
        if prop == cv2.CAP_PROP_FRAME_HEIGHT:
            return float(self.size[1])
        if prop == cv2.CAP_PROP_FPS:
            return self.rates
        if prop == cv2.CAP_PROP_FOURCC:
            return float(cv2.VideoWriter_fourcc(*self.fourcc))
        return 0.0

    def getBackendName(self) -> str:
        return "FAKE"

    def read(self) -> tuple[bool, Any]:
        if self.period:
            time.sleep(self.period)
        if self.left <= 0:
            return False, None
        self.left -= 1
        return True, np.zeros((self.size[1], self.size[0], 3), np.uint8)

    def release(self) -> None:
        self.released = True


def test_camera_mode_parses_and_rejects_with_the_expected_form() -> None:
    assert CameraMode.parse("320x240@25") == CameraMode(320, 240, 25.0)
    assert CameraMode.parse(" 1280X720 @ 59.94 ") == CameraMode(1280, 720, 59.94)
    for bad in ("320x240", "320x240@0", "8x8@30", "axb@30", "320x240@30fps"):
        with pytest.raises(ValueError, match="WIDTHxHEIGHT@FPS|16..7680|1..1000"):
            CameraMode.parse(bad)
    assert parse_fourcc("YUYV") == "YUYV" and parse_fourcc("Y8") == "Y8  "
    for bad in ("", "YUYV2", "YU-V", "    "):
        with pytest.raises(ValueError):
            parse_fourcc(bad)


def test_required_mode_the_camera_cannot_do_is_an_error_at_start_naming_what_it_delivers() -> None:
    cap = ModeCapture([(640, 480), (320, 240)], 30.0, ["YUYV", "MJPG"])
    cam = CameraSource("/dev/video9", width=320, height=240, fps=25.0, fourcc="YUYV", require_mode=True,
                       opener=lambda a: cap)
    with pytest.raises(CameraModeError) as ei:
        cam.read()
    msg = str(ei.value)
    assert "rate 30 frames/s" in msg and "320x240@25 YUYV" in msg and "--list-formats-ext" in msg
    assert "size" not in msg.split("not the")[0]  # the size was right
    assert cap.released
    cam.close()


def test_required_mode_met_opens_and_reports_the_mode_and_the_measured_rate(caplog: pytest.LogCaptureFixture) -> None:
    cap = ModeCapture([(640, 480), (320, 240)], 25.0, ["MJPG", "YUYV"], frames=10_000, period=0.01)
    cam = CameraSource("/dev/video9", width=320, height=240, fps=25.0, fourcc="YUYV", require_mode=True,
                       opener=lambda a: cap)
    cam.RATE_WINDOW = 0.3
    caplog.set_level("INFO", logger="swipenav_host.capture")
    t0 = time.monotonic()
    while time.monotonic() - t0 < 0.6:
        f = cam.read()
        assert f is not None and f.shape == (240, 320, 3)
    cam.close()
    assert "opened, 320x240 YUYV at 25 frames/s via FAKE" in caplog.text
    assert cam.measured_fps is not None and 40 < cam.measured_fps < 110  # one frame per 10 ms sleep


def test_wrong_mode_after_an_unplug_is_a_failed_attempt_then_the_camera_is_taken_back() -> None:
    good = lambda: ModeCapture([(320, 240)], 25.0, ["YUYV"], frames=5)  # noqa: E731
    wrong = ModeCapture([(640, 480)], 25.0, ["YUYV"])  # re-probed, not set up yet
    caps = [good(), wrong, good()]
    outages: list[str] = []
    cam = CameraSource("0", width=320, height=240, fps=25.0, require_mode=True, retry_initial=0.01,
                       retry_max=0.02, opener=lambda a: caps.pop(0) if caps else ModeCapture([(1, 1)], 1.0, ["?"]))
    cam.on_outage = outages.append
    frames = [cam.read() for _ in range(8)]
    cam.close()
    assert all(f is not None for f in frames)
    assert any("lost" in m for m in outages) and any("back after 2 attempt(s)" in m for m in outages), outages
    assert wrong.released


def test_idle_runs_while_no_frame_comes_and_stop_ends_the_read() -> None:
    stop = threading.Event()
    ticks: list[float] = []

    def never(arg: Any) -> Any:
        cap = ModeCapture([(32, 32)], 30.0, ["YUYV"], frames=0)
        cap.isOpened = lambda: False  # type: ignore[method-assign]
        return cap

    cam = CameraSource("0", retry_initial=0.05, retry_max=0.1, opener=never, stop=stop.is_set,
                       sleep=lambda s: stop.wait(s))
    cam.idle = lambda: ticks.append(time.monotonic())
    threading.Timer(0.5, stop.set).start()
    t0 = time.monotonic()
    assert cam.read() is None  # stopped, not an error
    assert 0.4 < time.monotonic() - t0 < 2.0
    assert len(ticks) >= 10 and max(np.diff(ticks)) < 0.1  # every 20 ms while waiting
    cam.close()


@pytest.mark.parametrize("args, needle", [
    (["--camera-mode", "640x480"], "--camera-mode"),
    (["--camera-mode", "640x480@0"], "--camera-mode"),
    (["--camera-fourcc", "TOOLONG"], "--camera-fourcc"),
])
def test_bad_camera_mode_options_are_one_line_errors_with_status_2(args: list[str], needle: str) -> None:
    exe = Path(sys.executable).parent / "gesture-daemon"
    r = subprocess.run([str(exe) if exe.exists() else "gesture-daemon", *args, "--dry-run"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2
    assert needle in r.stderr and "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1
