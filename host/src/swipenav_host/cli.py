# SPDX-License-Identifier: MIT
"""Command-line helpers shared by gesture-daemon, robotctl and the synth tool:
an ArgumentParser whose errors are one line (exit status 2, no traceback),
value parsers that name the expected form, python-can options, logging."""

from __future__ import annotations

import argparse
import logging
import os
import sys
from pathlib import Path
from typing import Any, NoReturn, TextIO

import can


class UsageError(Exception):
    """Bad command-line or file input: reported on one line, exit status 2."""


class ArgParser(argparse.ArgumentParser):
    """argparse with a one-line error: 'prog: error: MESSAGE (see prog --help)'."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("formatter_class", argparse.RawDescriptionHelpFormatter)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> NoReturn:  # noqa: D401 - argparse API
        self.fail(message)

    def fail(self, message: str) -> NoReturn:
        sys.stderr.write(f"{self.prog}: error: {message} (see {self.prog} --help)\n")
        sys.exit(2)


def write_output(path: str | None, text: str, out: TextIO) -> None:
    """Writes text to the -o/--output file, or to out without one."""
    if not path:
        out.write(text)
        return
    try:
        Path(path).write_text(text)
    except OSError as exc:
        raise UsageError(f"-o {path}: cannot write: {exc.strerror}") from None


def positive_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number (expected a number > 0)") from None
    if not v > 0 or v != v or v == float("inf"):
        raise argparse.ArgumentTypeError(f"{text!r}: expected a number > 0")
    return v


def nonneg_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number (expected a number >= 0)") from None
    if not v >= 0 or v == float("inf"):
        raise argparse.ArgumentTypeError(f"{text!r}: expected a number >= 0")
    return v


def node_id(text: str) -> int:
    try:
        v = int(text, 0)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected a node id, an integer 0..63") from None
    if not 0 <= v <= 63:
        raise argparse.ArgumentTypeError(f"{v}: expected a node id, an integer 0..63")
    return v


def interface_name(text: str) -> str:
    if text not in can.interfaces.VALID_INTERFACES:
        known = ", ".join(sorted(can.interfaces.VALID_INTERFACES))
        raise argparse.ArgumentTypeError(f"{text!r}: expected a python-can interface, one of: {known}")
    return text


def bitrate(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected a bit rate in bit/s, e.g. 500000") from None
    if not 1000 <= v <= 8_000_000:
        raise argparse.ArgumentTypeError(f"{v}: expected a bit rate 1000..8000000 bit/s, e.g. 500000")
    return v


CAN_HELP = (
    "CAN: without --interface/--channel/--bitrate, python-can's own configuration is used "
    "(the CAN_INTERFACE, CAN_CHANNEL, CAN_BITRATE environment variables, then ~/.canrc or "
    "~/can.conf, section [default]), so the same command drives vcan0 (socketcan), a USB adapter "
    "(slcan, pcan, kvaser, gs_usb, ...) or python-can's virtual bus."
)


def add_can_arguments(ap: argparse.ArgumentParser, *, with_node: bool = True) -> None:
    g = ap.add_argument_group("CAN bus (python-can)")
    g.add_argument("--interface", type=interface_name, metavar="NAME",
                   help="python-can interface: socketcan, slcan, pcan, kvaser, virtual, ... "
                        "(default: CAN_INTERFACE or the python-can config file)")
    g.add_argument("--channel", metavar="CH",
                   help="channel of that interface, e.g. vcan0, can0, /dev/ttyACM0, PCAN_USBBUS1 "
                        "(default: CAN_CHANNEL or the python-can config file)")
    g.add_argument("--bitrate", type=bitrate, metavar="BIT/S",
                   help="bit rate for interfaces that set it, e.g. 500000 (default: the config file's, "
                        "or the interface's)")
    if with_node:
        g.add_argument("--node", type=node_id, metavar="N",
                       help="robot node id 0..63: frames go to (N << 5) | command id (default 0)")


def bus_kwargs(interface: str | None, channel: str | None, bitrate_: int | None) -> dict[str, Any]:
    """Only the options that were given: python-can fills the rest from its config."""
    kw: dict[str, Any] = {}
    if interface:
        kw["interface"] = interface
    if channel:
        kw["channel"] = channel
    if bitrate_:
        kw["bitrate"] = bitrate_
    return kw


def describe_bus(kw: dict[str, Any]) -> str:
    env = {k: os.environ[k] for k in ("CAN_INTERFACE", "CAN_CHANNEL", "CAN_BITRATE") if k in os.environ}
    given = ", ".join(f"{k}={v}" for k, v in kw.items()) or "python-can defaults"
    return given + (f" (env {', '.join(f'{k}={v}' for k, v in env.items())})" if env and not kw else "")


def setup_logging(verbose: bool | int = False, quiet: bool = False) -> None:
    level = logging.DEBUG if verbose else (logging.WARNING if quiet else logging.INFO)
    logging.basicConfig(level=level, format="%(name)s: %(levelname)s: %(message)s", stream=sys.stderr, force=True)
    # python-can's own chatter (e.g. the uptime notice) is not ours to show
    logging.getLogger("can").setLevel(logging.DEBUG if verbose else logging.ERROR)


def quiet_opencv(verbose: bool = False) -> None:
    """OpenCV's own warnings (camera probing, FFmpeg) would bury our messages."""
    import cv2

    try:
        cv2.utils.logging.setLogLevel(
            cv2.utils.logging.LOG_LEVEL_WARNING if verbose else cv2.utils.logging.LOG_LEVEL_SILENT
        )
    except AttributeError:  # pragma: no cover - old OpenCV
        pass
