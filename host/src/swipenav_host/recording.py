# SPDX-License-Identifier: MIT
"""Session recordings as MCAP, the file format Foxglove and the robotics
tools open: the camera, the detections and swipes, every CAN frame raw and
decoded, the robot's pose and the map.

Written with the Foxglove SDK (``foxglove-sdk``: ``foxglove.open_mcap`` on a
private ``foxglove.Context``, typed channels of ``foxglove.messages`` for the
well-known schemas, ``foxglove.Channel`` with our own JSON schemas for the
rest). The SDK takes a log time in nanoseconds per message and any JSON
schema, which is all a raw CAN channel needs, so the lower-level ``mcap``
writer is not used; files are read back with the ``mcap`` package's reader.

Topics (all times are MCAP log times in ns; frame ids ``map`` and ``camera``):

======================  ======================  ===================================
topic                   schema (encoding)       what
======================  ======================  ===================================
/can/frames             swipenav.CanFrame       every CAN frame raw: interface, id,
                        (json)                  flags, dlc, data, direction
/can/<Message>          swipenav.<Message>      each frame the DBC knows, decoded
                        (json)                  (node + physical signal values)
/operator/w_o           swipenav.WoRequest      w_o the operator requests
/robot/pose             foxglove.PoseInFrame    the robot's (estimated) pose
/robot/path             foxglove.PosesInFrame   its trail (a point every 2 cm, sent
                                                every 0.5 s)
/map/scene              foxglove.SceneUpdate    obstacle table and goal (full
                                                snapshot on every change)
/camera/image           foxglove.CompressedImage  JPEG frames at a bounded rate
/camera/annotations     foxglove.ImageAnnotations  the blobs and the pen on each image
/camera/detections      swipenav.Detections     lit blobs and the pen, per frame
/gesture/swipes         swipenav.Swipe          each swipe
======================  ======================  ===================================

candump ``-l`` logs convert to MCAP and back without loss (``swipenav-mcap``):
the parser below is the project's own because python-can's log reader keeps
timestamps as floats and drops remote-frame lengths, error-frame data and the
raw DLC, and its writer always appends a direction.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import queue
import re
import sys
import threading
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator, Mapping, Optional, Sequence

import can

from . import __version__, protocol

log = logging.getLogger(__name__)

TOPIC_CAN = "/can/frames"
TOPIC_DECODED = "/can/{name}"
TOPIC_W_O = "/operator/w_o"
TOPIC_POSE = "/robot/pose"
TOPIC_PATH = "/robot/path"
TOPIC_ANNOTATIONS = "/camera/annotations"
PATH_STEP_M = 0.02  # a trail point every 2 cm of travel
PATH_PERIOD_NS = 500_000_000  # the trail is republished at most every 0.5 s of log time
PATH_MAX_POINTS = 5000
TOPIC_SCENE = "/map/scene"
TOPIC_IMAGE = "/camera/image"
TOPIC_DETECTIONS = "/camera/detections"
TOPIC_SWIPES = "/gesture/swipes"
TOPIC_TARGET = "/operator/target"
TOPIC_EVENTS = "/daemon/events"
MAP_FRAME = "map"
CAMERA_FRAME = "camera"
CANDUMP_METADATA = "candump"  # MCAP metadata record: how the log's timestamps were written

CAN_EFF_MASK = 0x1FFFFFFF
CAN_ERR_FLAG = 0x20000000
FD_LENGTHS = frozenset((*range(9), 12, 16, 20, 24, 32, 48, 64))
DIRECTIONS = ("tx", "rx", "")


class RecordingError(Exception):
    """A file that cannot be read or written as asked (one-line message)."""


# ---------------------------------------------------------------- raw frames

@dataclass(frozen=True)
class RawFrame:
    """One CAN frame as candump logs it. dlc is the data length in bytes
    (for a remote frame: the length it asks for); len8_dlc is a classic
    frame's raw DLC 9..15 when it differs from 8 (candump's ``_X``);
    direction is "tx", "rx" or "" (not known)."""

    t_ns: int
    interface: str
    id: int
    extended: bool = False
    remote: bool = False
    error: bool = False
    fd: bool = False
    fd_flags: int = 0
    dlc: int = 0
    len8_dlc: int = 0
    data: bytes = b""
    direction: str = ""

    def to_json(self) -> dict[str, Any]:
        return {"interface": self.interface, "id": self.id, "extended": self.extended,
                "remote": self.remote, "error": self.error, "fd": self.fd, "fd_flags": self.fd_flags,
                "dlc": self.dlc, "len8_dlc": self.len8_dlc, "data": list(self.data),
                "direction": self.direction}

    @classmethod
    def from_json(cls, t_ns: int, d: Mapping[str, Any]) -> "RawFrame":
        try:
            f = cls(t_ns=int(t_ns), interface=str(d["interface"]), id=int(d["id"]), extended=bool(d["extended"]),
                    remote=bool(d["remote"]), error=bool(d["error"]), fd=bool(d["fd"]),
                    fd_flags=int(d["fd_flags"]), dlc=int(d["dlc"]), len8_dlc=int(d["len8_dlc"]),
                    data=bytes(d["data"]), direction=str(d["direction"]))
        except (KeyError, TypeError, ValueError) as exc:
            raise RecordingError(f"not a {TOPIC_CAN} message: {exc}") from None
        return f

    def to_can_message(self) -> can.Message:
        return can.Message(timestamp=self.t_ns / 1e9, arbitration_id=self.id, is_extended_id=self.extended,
                           is_remote_frame=self.remote, is_error_frame=self.error, is_fd=self.fd,
                           bitrate_switch=bool(self.fd_flags & 1), error_state_indicator=bool(self.fd_flags & 2),
                           dlc=self.dlc, data=None if self.remote else self.data, channel=self.interface,
                           is_rx=self.direction != "tx")

    @classmethod
    def from_can_message(cls, msg: can.Message, t_ns: int, direction: str, interface: str) -> "RawFrame":
        remote = bool(msg.is_remote_frame)
        data = b"" if remote else bytes(msg.data or b"")
        flags = (1 if msg.bitrate_switch else 0) | (2 if msg.error_state_indicator else 0)
        return cls(t_ns=t_ns, interface=interface, id=int(msg.arbitration_id) & CAN_EFF_MASK,
                   extended=bool(msg.is_extended_id) or bool(msg.is_error_frame), remote=remote,
                   error=bool(msg.is_error_frame), fd=bool(msg.is_fd), fd_flags=flags if msg.is_fd else 0,
                   dlc=int(msg.dlc) if remote else len(data), data=data, direction=direction)


# candump -l: "(SEC.FRAC) IFACE FRAME [R|T]"; FRAME is ID#DATA, ID#R[len],
# ID#DATA_X (raw DLC) or ID##F<DATA> (CAN FD, F = flags nibble)
_LINE_RE = re.compile(r"^\((\d{1,12})\.(\d{1,9})\)\s+(\S{1,32})\s+(\S+)(?:\s+([RT]))?$")
_CC_RE = re.compile(r"^([0-9A-Fa-f]{3}|[0-9A-Fa-f]{8})#(?:([Rr])([0-8])?|((?:[0-9A-Fa-f]{2}){0,8}))"
                    r"(?:_([9A-Fa-f]))?$")
_FD_RE = re.compile(r"^([0-9A-Fa-f]{3}|[0-9A-Fa-f]{8})##([0-9A-Fa-f])((?:[0-9A-Fa-f]{2}){0,64})$")


@dataclass(frozen=True)
class ParsedLine:
    frame: RawFrame
    seconds_text: str
    fraction_digits: int
    canonical: bool = True  # single spaces, upper-case hex: formats back to the same text


def _parse_id(text: str) -> tuple[int, bool, bool]:
    """(id, extended, error) of a candump id field."""
    v = int(text, 16)
    if len(text) == 3:
        if v > 0x7FF:
            raise ValueError(f"standard id {text} exceeds 7FF")
        return v, False, False
    if v & CAN_ERR_FLAG and not v & ~(CAN_ERR_FLAG | CAN_EFF_MASK):
        return v & CAN_EFF_MASK, True, True
    if v > CAN_EFF_MASK:
        raise ValueError(f"extended id {text} exceeds 1FFFFFFF (and is not an error frame 2xxxxxxx)")
    return v, True, False


def parse_candump_line(line: str) -> Optional[ParsedLine]:
    """One candump -l line; None for a blank line; ValueError saying what is wrong."""
    s = line.rstrip("\r\n").strip()
    if not s:
        return None
    m = _LINE_RE.match(s)
    if not m:
        raise ValueError("expected a candump -l line '(SECONDS.FRACTION) IFACE ID#DATA', e.g. "
                         "'(1700000000.000100) can0 123#DEADBEEF'")
    sec, frac, iface, frame, dirn = m.groups()
    t_ns = int(sec) * 1_000_000_000 + int(frac.ljust(9, "0"))
    direction = {"R": "rx", "T": "tx", None: ""}[dirn]
    if "#" not in frame:
        raise ValueError(f"frame {frame!r} is not ID#DATA")
    if re.search(r"#[^#]*:", frame) or "###" in frame:
        raise ValueError(f"frame {frame!r}: CAN XL frames are not supported")
    fd = _FD_RE.match(frame)
    if fd:
        ident, ext, err = _parse_id(fd.group(1))
        data = bytes.fromhex(fd.group(3))
        if len(data) not in FD_LENGTHS:
            raise ValueError(f"frame {frame!r}: {len(data)} data bytes is not a CAN FD length "
                             "(0..8, 12, 16, 20, 24, 32, 48, 64)")
        f = RawFrame(t_ns, iface, ident, ext, error=err, fd=True, fd_flags=int(fd.group(2), 16),
                     dlc=len(data), data=data, direction=direction)
        return ParsedLine(f, sec, len(frac), _canonical(s, frame))
    cc = _CC_RE.match(frame)
    if not cc:
        raise ValueError(f"frame {frame!r} is not ID#DATA (3 or 8 hex digit id, 0..8 data bytes as hex "
                         "pairs), ID#R[len], ID#DATA_X or ID##FLAGS<DATA>")
    ident, ext, err = _parse_id(cc.group(1))
    raw_dlc = int(cc.group(5), 16) if cc.group(5) else 0
    if cc.group(2):
        dlc, data, remote = int(cc.group(3) or 0), b"", True
    else:
        data, remote = bytes.fromhex(cc.group(4)), False
        dlc = len(data)
    if raw_dlc and dlc != 8:
        raise ValueError(f"frame {frame!r}: a raw DLC _{cc.group(5)} needs a length of 8")
    f = RawFrame(t_ns, iface, ident, ext, remote=remote, error=err, dlc=dlc, len8_dlc=raw_dlc, data=data,
                 direction=direction)
    return ParsedLine(f, sec, len(frac), _canonical(s, frame))


def _canonical(line: str, frame: str) -> bool:
    return "  " not in line and "\t" not in line and frame == frame.upper()


def format_candump_line(f: RawFrame, *, seconds_width: int = 0, fraction_digits: int = 6) -> str:
    """The candump -l line of a frame (no newline), as can-utils writes it."""
    sec, rest = divmod(f.t_ns, 1_000_000_000)
    if fraction_digits < 9 and rest % 10 ** (9 - fraction_digits):
        fraction_digits = 9  # keep what a coarser format would round away
    frac = str(rest // 10 ** (9 - fraction_digits)).zfill(fraction_digits)
    if f.error:
        ident = f"{f.id | CAN_ERR_FLAG:08X}"
    elif f.extended:
        ident = f"{f.id:08X}"
    else:
        ident = f"{f.id:03X}"
    if f.fd:
        body = f"#{f.fd_flags:X}{f.data.hex().upper()}"
    elif f.remote:
        body = "R" + (str(f.dlc) if f.dlc else "")
    else:
        body = f.data.hex().upper()
    if f.len8_dlc and not f.fd:
        body += f"_{f.len8_dlc:X}"
    suffix = {"rx": " R", "tx": " T"}.get(f.direction, "")
    return f"({str(sec).zfill(seconds_width)}.{frac}) {f.interface} {ident}#{body}{suffix}"


@dataclass
class CandumpLog:
    frames: list[RawFrame]
    seconds_width: int  # the seconds were zero-padded to this many digits (0: not padded)
    fraction_digits: int
    exact: bool  # the lines' timestamp layout is uniform, so the text comes back byte for byte


def read_candump(path: str | Path) -> CandumpLog:
    """Read a candump -l log; RecordingError 'FILE:LINE: reason' on a bad line."""
    p = Path(path)
    try:
        text = p.read_bytes().decode("ascii")
    except OSError as exc:
        raise RecordingError(f"{p}: cannot read ({exc.strerror or exc})") from None
    except UnicodeDecodeError as exc:
        raise RecordingError(f"{p}: not a candump -l log (byte {exc.start} is not ASCII)") from None
    frames: list[RawFrame] = []
    padded: set[int] = set()
    min_len = 99
    fracs: set[int] = set()
    spaced = True
    for n, line in enumerate(text.splitlines(), 1):
        try:
            pl = parse_candump_line(line)
        except ValueError as exc:
            raise RecordingError(f"{p}:{n}: {exc}") from None
        if pl is None:
            continue
        frames.append(pl.frame)
        spaced = spaced and pl.canonical
        fracs.add(pl.fraction_digits)
        min_len = min(min_len, len(pl.seconds_text))
        if len(pl.seconds_text) > 1 and pl.seconds_text[0] == "0":
            padded.add(len(pl.seconds_text))
    if not frames:
        raise RecordingError(f"{p}: no frames (expected candump -l lines '(SECONDS.FRACTION) IFACE ID#DATA')")
    # candump pads the seconds to 10 digits, the scenario compiler does not pad:
    # a file that does one or the other throughout comes back byte for byte
    width = max(padded) if padded else 0
    exact = len(padded) <= 1 and min_len >= width and len(fracs) == 1 and spaced
    return CandumpLog(frames, width, fracs.pop() if len(fracs) == 1 else 9, exact)


def write_candump(path: str | Path, frames: Iterable[RawFrame], *, seconds_width: int = 0,
                  fraction_digits: int = 6) -> int:
    p = Path(path)
    n = 0
    try:
        with p.open("w", encoding="ascii", newline="\n") as fh:
            for f in frames:
                fh.write(format_candump_line(f, seconds_width=seconds_width, fraction_digits=fraction_digits) + "\n")
                n += 1
    except OSError as exc:
        raise RecordingError(f"{p}: cannot write ({exc.strerror or exc})") from None
    return n


# ---------------------------------------------------------------- schemas

def _obj(props: Mapping[str, Any], title: str) -> dict[str, Any]:
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", "title": title, "type": "object",
            "properties": dict(props), "required": list(props)}


INT, NUM, BOOL, STR = {"type": "integer"}, {"type": "number"}, {"type": "boolean"}, {"type": "string"}
SCHEMAS: dict[str, dict[str, Any]] = {
    "swipenav.CanFrame": _obj({
        "interface": {**STR, "description": "CAN interface (candump's device name)"},
        "id": {**INT, "description": "11- or 29-bit identifier (error frames: the error class bits)"},
        "extended": BOOL, "remote": BOOL, "error": BOOL, "fd": BOOL,
        "fd_flags": {**INT, "description": "CAN FD flags: 1 BRS, 2 ESI, 4 FDF"},
        "dlc": {**INT, "description": "data length in bytes (remote frame: the length asked for)"},
        "len8_dlc": {**INT, "description": "raw DLC 9..15 of a classic 8-byte frame, else 0"},
        "data": {"type": "array", "items": {"type": "integer", "minimum": 0, "maximum": 255}},
        "direction": {"type": "string", "enum": list(DIRECTIONS),
                      "description": "tx: sent by the recording side, rx: received, empty: not known"},
    }, "One raw CAN frame"),
    "swipenav.WoRequest": _obj({"w_o": NUM, "previous": {"type": ["number", "null"]}, "clamped": BOOL,
                                "sent": {**BOOL, "description": "the SetWeights frame went out (it is on /can/frames)"},
                                "source": {**STR, "description": "initial, swipe or scenario"}},
                               "w_o requested by the operator"),
    "swipenav.TargetRequest": _obj({"target": NUM, "previous": {"type": ["number", "null"]}, "clamped": BOOL,
                                    "sent": BOOL}, "Clearance target requested by the operator (auto mode) [m]"),
    "swipenav.Swipe": {**_obj({"frame": INT, "t": {**NUM, "description": "frame time [s]"}, "direction": STR,
                               "x": NUM, "y": NUM, "dx": {**NUM, "description": "frame widths"},
                               "speed": {**NUM, "description": "frame widths per second"},
                               "duration": {**NUM, "description": "[s]"}}, "A detected swipe"),
                       "required": ["frame", "t", "direction"]},
    "swipenav.DaemonEvent": {**_obj({"event": {**STR, "description": "start, swipe, w_o, target, robot_w_o, "
                                                                     "reject, can, camera, steer, end"}},
                                    "One gesture-daemon --json event"), "additionalProperties": True},
    "swipenav.Detections": _obj({
        "frame": INT, "t": NUM, "width": INT, "height": INT,
        "pen": {"type": ["object", "null"], "description": "the tracked pen (x, y pixels, track id)"},
        "candidates": {"type": "array", "items": {"type": "object"}},
    }, "Lit blobs of one camera frame and the pen"),
}


def _decoded_schema(name: str) -> dict[str, Any]:
    msg = protocol.message(name)
    props: dict[str, Any] = {"node": INT}
    for sig in msg.signals:
        props[sig.name] = {**NUM, "description": f"{sig.comment or ''} [{sig.unit or '-'}]".strip()}
        if sig.choices:
            props[f"{sig.name}_name"] = STR
    return _obj(props, f"{name} (protocol/swipenav.dbc), decoded")


# ---------------------------------------------------------------- the writer

@dataclass
class ObstacleShape:
    shape: str  # "circle" | "box"
    x: float
    y: float
    half_x: float  # circle: the radius
    half_y: float
    label: str = ""
    alpha: float = 0.6


def _quat_z(theta: float) -> Any:
    from foxglove.messages import Quaternion

    return Quaternion(x=0.0, y=0.0, z=math.sin(theta / 2.0), w=math.cos(theta / 2.0))


def _stamp(t_ns: int) -> Any:
    from foxglove.messages import Timestamp

    return Timestamp(sec=t_ns // 1_000_000_000, nsec=t_ns % 1_000_000_000)


class McapSession:
    """A synchronous MCAP writer for one recording (one thread at a time).

    can_frame() records a frame raw and, when the DBC knows it, decoded; for
    the frames of `node` (None: the first node seen) Pose frames become
    /robot/pose and ObstacleSet / ObstacleRemove / SetGoal frames the map
    (turn either off when the caller has better sources, e.g. a SIL trace)."""

    def __init__(self, path: str | Path, *, node: Optional[int] = None, pose_from_frames: bool = True,
                 scene_from_frames: bool = True, metadata: Mapping[str, str] | None = None) -> None:
        import foxglove
        from foxglove.mcap import MCAPWriteOptions

        p = Path(path)
        if not p.parent.is_dir():
            raise RecordingError(f"{p}: no such directory {p.parent} (expected a writable .mcap path)")
        if p.is_dir():
            raise RecordingError(f"{p}: is a directory (expected a writable .mcap path)")
        self.path = p
        self._ctx = foxglove.Context()
        try:
            self._writer = foxglove.open_mcap(str(p), allow_overwrite=True, context=self._ctx,
                                              writer_options=MCAPWriteOptions(profile="", compression_threads=0))
        except Exception as exc:  # noqa: BLE001 - the SDK raises its own error types
            raise RecordingError(f"{p}: cannot write an MCAP file there ({exc})") from None
        self._channels: dict[str, Any] = {}
        self.counts: dict[str, int] = {}
        self.node = node
        self.pose_from_frames = pose_from_frames
        self.scene_from_frames = scene_from_frames
        self._obstacles: dict[int, ObstacleShape] = {}
        self._goal: Optional[tuple[float, float]] = None
        self._trail: list[tuple[float, float, float]] = []
        self._trail_sent_ns: Optional[int] = None
        self._trail_dirty = False
        self._trail_last_ns = 0
        self.closed = False
        self._writer.write_metadata("swipenav", {"writer": f"swipenav_host.recording {__version__}",
                                                 **dict(metadata or {})})

    # ---------------------------------------------------------- channels
    def _json_channel(self, topic: str, schema_name: str, schema: Mapping[str, Any] | None = None) -> Any:
        ch = self._channels.get(topic)
        if ch is None:
            import foxglove

            schema = schema or SCHEMAS.get(schema_name) or _decoded_schema(schema_name.split(".", 1)[1])

            ch = foxglove.Channel(topic, schema=foxglove.Schema(name=schema_name, encoding="jsonschema",
                                                                data=json.dumps(schema).encode()),
                                  message_encoding="json", context=self._ctx)
            self._channels[topic] = ch
        return ch

    def _typed_channel(self, topic: str, cls_name: str) -> Any:
        ch = self._channels.get(topic)
        if ch is None:
            import foxglove.channels as fc

            ch = getattr(fc, cls_name)(topic, context=self._ctx)
            self._channels[topic] = ch
        return ch

    def _count(self, topic: str) -> None:
        self.counts[topic] = self.counts.get(topic, 0) + 1

    def json(self, topic: str, schema_name: str, t_ns: int, obj: Mapping[str, Any],
             schema: Mapping[str, Any] | None = None) -> None:
        """A JSON message; schema: a JSON schema for a schema_name not in SCHEMAS
        (default: the DBC message swipenav.<Name>)."""
        self._json_channel(topic, schema_name, schema).log(
            json.dumps(obj, separators=(",", ":")).encode(), log_time=t_ns)
        self._count(topic)

    def write_metadata(self, name: str, data: Mapping[str, str]) -> None:
        self._writer.write_metadata(name, dict(data))

    # ---------------------------------------------------------- messages
    def can_frame(self, f: RawFrame) -> None:
        self.json(TOPIC_CAN, "swipenav.CanFrame", f.t_ns, f.to_json())
        if f.extended or f.error or f.remote or f.fd:
            return
        try:
            d = protocol.decode(f.to_can_message())
        except protocol.ProtocolError as exc:
            log.debug("frame %03X not decoded: %s", f.id, exc)
            return
        if d is None:
            return
        dbc = protocol.message(d.name)
        obj: dict[str, Any] = {"node": d.node_id}
        for sig in dbc.signals:
            v = d.signals[sig.name]
            obj[sig.name] = float(v) if sig.is_float or sig.scale != 1 or sig.offset else int(v)
            if sig.choices:
                obj[f"{sig.name}_name"] = str(sig.choices.get(int(v), v))
        self.json(TOPIC_DECODED.format(name=d.name), f"swipenav.{d.name}", f.t_ns, obj)
        if self.node is None:
            self.node = d.node_id
        if d.node_id != self.node:
            return
        s = d.signals
        if d.name == "Pose" and self.pose_from_frames:
            self.pose(f.t_ns, float(s["x"]), float(s["y"]), float(s["theta"]))
        elif self.scene_from_frames and d.name in ("ObstacleSet", "ObstacleRemove", "SetGoal"):
            if d.name == "ObstacleSet":
                shape = "box" if int(s["shape"]) == 1 else "circle"
                self._obstacles[int(s["index"])] = ObstacleShape(shape, float(s["x"]), float(s["y"]),
                                                                 float(s["half_x"]), float(s["half_y"]))
            elif d.name == "ObstacleRemove":
                if int(s["all"]):
                    self._obstacles.clear()
                else:
                    self._obstacles.pop(int(s["index"]), None)
            else:
                self._goal = (float(s["goal_x"]), float(s["goal_y"]))
            self.scene(f.t_ns, self._obstacles, self._goal)

    def pose(self, t_ns: int, x: float, y: float, theta: float, topic: str = TOPIC_POSE) -> None:
        from foxglove.messages import Pose, PoseInFrame, Vector3

        msg = PoseInFrame(timestamp=_stamp(t_ns), frame_id=MAP_FRAME,
                          pose=Pose(position=Vector3(x=x, y=y, z=0.0), orientation=_quat_z(theta)))
        self._typed_channel(topic, "PoseInFrameChannel").log(msg, log_time=t_ns)
        self._count(topic)
        if topic == TOPIC_POSE:
            self._trail_last_ns = t_ns
            if not self._trail or math.hypot(x - self._trail[-1][0], y - self._trail[-1][1]) >= PATH_STEP_M:
                self._trail.append((x, y, theta))
                del self._trail[:-PATH_MAX_POINTS]
                self._trail_dirty = True
            if self._trail_dirty and (self._trail_sent_ns is None or t_ns - self._trail_sent_ns >= PATH_PERIOD_NS):
                self._send_trail(t_ns)

    def _send_trail(self, t_ns: int) -> None:
        from foxglove.messages import Pose, PosesInFrame, Vector3

        poses = [Pose(position=Vector3(x=x, y=y, z=0.0), orientation=_quat_z(th)) for x, y, th in self._trail]
        self._typed_channel(TOPIC_PATH, "PosesInFrameChannel").log(
            PosesInFrame(timestamp=_stamp(t_ns), frame_id=MAP_FRAME, poses=poses), log_time=t_ns)
        self._count(TOPIC_PATH)
        self._trail_sent_ns, self._trail_dirty, self._trail_last_ns = t_ns, False, t_ns

    def scene(self, t_ns: int, obstacles: Mapping[int, ObstacleShape], goal: Optional[tuple[float, float]]) -> None:
        """A complete snapshot of the map: every entity is deleted and the
        current ones sent, so a panel that seeks shows the right table."""
        from foxglove.messages import (Color, CubePrimitive, CylinderPrimitive, Pose, SceneEntity,
                                       SceneEntityDeletion, SceneEntityDeletionType, SceneUpdate, SpherePrimitive,
                                       TextPrimitive, Vector3)

        stamp = _stamp(t_ns)
        height = 0.2
        entities = []
        for index, ob in sorted(obstacles.items()):
            pose = Pose(position=Vector3(x=ob.x, y=ob.y, z=height / 2), orientation=_quat_z(0.0))
            colour = Color(r=0.85, g=0.2, b=0.15, a=ob.alpha)
            cubes, cyls = [], []
            if ob.shape == "box":
                cubes.append(CubePrimitive(pose=pose, size=Vector3(x=2 * ob.half_x, y=2 * ob.half_y, z=height),
                                           color=colour))
            else:
                cyls.append(CylinderPrimitive(pose=pose, size=Vector3(x=2 * ob.half_x, y=2 * ob.half_x, z=height),
                                              bottom_scale=1.0, top_scale=1.0, color=colour))
            entities.append(SceneEntity(timestamp=stamp, frame_id=MAP_FRAME, id=ob.label or f"obstacle/{index}",
                                        cubes=cubes, cylinders=cyls))
        if goal is not None:
            gp = Pose(position=Vector3(x=goal[0], y=goal[1], z=0.05), orientation=_quat_z(0.0))
            tp = Pose(position=Vector3(x=goal[0], y=goal[1], z=0.3), orientation=_quat_z(0.0))
            entities.append(SceneEntity(
                timestamp=stamp, frame_id=MAP_FRAME, id="goal",
                spheres=[SpherePrimitive(pose=gp, size=Vector3(x=0.1, y=0.1, z=0.1),
                                         color=Color(r=0.1, g=0.8, b=0.2, a=1.0))],
                texts=[TextPrimitive(pose=tp, billboard=True, font_size=14.0, scale_invariant=True,
                                     color=Color(r=1.0, g=1.0, b=1.0, a=1.0), text="goal")]))
        msg = SceneUpdate(deletions=[SceneEntityDeletion(timestamp=stamp, type=SceneEntityDeletionType.All)],
                          entities=entities)
        self._typed_channel(TOPIC_SCENE, "SceneUpdateChannel").log(msg, log_time=t_ns)
        self._count(TOPIC_SCENE)

    def image(self, t_ns: int, jpeg: bytes, detections: Mapping[str, Any] | None = None) -> None:
        """A JPEG camera frame; with detections (a /camera/detections message)
        also the ImageAnnotations the Image panel draws on it (same stamp)."""
        from foxglove.messages import CircleAnnotation, Color, CompressedImage, ImageAnnotations, Point2

        stamp = _stamp(t_ns)
        self._typed_channel(TOPIC_IMAGE, "CompressedImageChannel").log(
            CompressedImage(timestamp=stamp, frame_id=CAMERA_FRAME, data=jpeg, format="jpeg"), log_time=t_ns)
        self._count(TOPIC_IMAGE)
        if detections is None:
            return
        circles = [CircleAnnotation(timestamp=stamp, position=Point2(x=c["x"], y=c["y"]),
                                    diameter=max(float(c["diameter"]) * 2.0, 8.0), thickness=1.5,
                                    outline_color=Color(r=1.0, g=0.5, b=0.0, a=1.0))
                   for c in detections.get("candidates", [])]
        pen = detections.get("pen")
        if pen:
            circles.append(CircleAnnotation(timestamp=stamp, position=Point2(x=pen["x"], y=pen["y"]), diameter=24.0,
                                            thickness=3.0, outline_color=Color(r=1.0, g=1.0, b=0.0, a=1.0)))
        self._typed_channel(TOPIC_ANNOTATIONS, "ImageAnnotationsChannel").log(
            ImageAnnotations(circles=circles), log_time=t_ns)
        self._count(TOPIC_ANNOTATIONS)

    def close(self) -> None:
        if not self.closed:
            self.closed = True
            if self._trail_dirty:
                self._send_trail(self._trail_last_ns)  # the trail up to the last pose
            self._writer.close()


# ---------------------------------------------------------------- reading

def open_reader(path: str | Path) -> Any:
    """(file, mcap reader) or RecordingError for a file that is not MCAP."""
    from mcap.reader import make_reader

    p = Path(path)
    try:
        fh = p.open("rb")
    except OSError as exc:
        raise RecordingError(f"{p}: cannot read ({exc.strerror or exc})") from None
    try:
        magic = fh.read(8)
        fh.seek(0)
        if magic != b"\x89MCAP0\r\n":
            raise RecordingError(f"{p}: not an MCAP file (expected the MCAP magic bytes)")
        return fh, make_reader(fh)
    except RecordingError:
        fh.close()
        raise


def read_can_frames(path: str | Path) -> tuple[list[RawFrame], dict[str, str]]:
    """The /can/frames messages of an MCAP file in recorded order, and its
    candump metadata (seconds_width, fraction_digits) if it has any."""
    from mcap.exceptions import McapError

    p = Path(path)
    fh, reader = open_reader(p)
    frames: list[tuple[int, int, RawFrame]] = []
    meta: dict[str, str] = {}
    try:
        with fh:
            for n, (_, channel, message) in enumerate(reader.iter_messages(topics=[TOPIC_CAN], log_time_order=False)):
                if channel.message_encoding != "json":
                    raise RecordingError(f"{p}: {TOPIC_CAN} is {channel.message_encoding!r}, expected json")
                try:
                    obj = json.loads(message.data)
                except ValueError:
                    raise RecordingError(f"{p}: {TOPIC_CAN} message {n} is not JSON") from None
                try:
                    frames.append((message.log_time, n, RawFrame.from_json(message.log_time, obj)))
                except RecordingError as exc:
                    raise RecordingError(f"{p}: message {n}: {exc}") from None
            for rec in reader.iter_metadata():
                if rec.name == CANDUMP_METADATA:
                    meta = dict(rec.metadata)
    except (McapError, ValueError, EOFError, OSError) as exc:
        raise RecordingError(f"{p}: not a readable MCAP file ({type(exc).__name__}: {exc})") from None
    if not frames:
        raise RecordingError(f"{p}: no {TOPIC_CAN} messages (not a swipenav recording?)")
    # file order is the recorded order (it keeps frames whose timestamps go back)
    return [f for _, _, f in frames], meta


def candump_to_mcap(src: str | Path, dst: str | Path, *, node: Optional[int] = None) -> dict[str, int]:
    cl = read_candump(src)
    if not cl.exact:
        log.warning("%s: the timestamps are not written in one layout: values are kept, their padding is not", src)
    ses = McapSession(dst, node=node, metadata={"source": str(src)})
    try:
        ses.write_metadata(CANDUMP_METADATA, {"seconds_width": str(cl.seconds_width),
                                              "fraction_digits": str(cl.fraction_digits), "source": Path(src).name})
        for f in cl.frames:
            ses.can_frame(f)
    finally:
        ses.close()
    return ses.counts


def mcap_to_candump(src: str | Path, dst: str | Path, *, only: str = "", keep_direction: bool = True,
                    relative: bool = False) -> int:
    """Write /can/frames as a candump -l log. The defaults undo candump2mcap
    exactly; only="tx" (or "rx"), keep_direction=False and relative=True
    (times from the first frame kept) make a log the SIL replays (--frames)."""
    frames, meta = read_can_frames(src)
    try:
        width = int(meta.get("seconds_width", 0))
        digits = int(meta.get("fraction_digits", 6))
    except ValueError:
        width, digits = 0, 6
    if only:
        frames = [f for f in frames if f.direction == only]
        if not frames:
            raise RecordingError(f"{src}: no {only} frames in {TOPIC_CAN}")
    if relative:
        t0 = frames[0].t_ns
        frames = [replace(f, t_ns=f.t_ns - t0) for f in frames]
        if any(f.t_ns < 0 for f in frames):
            raise RecordingError(f"{src}: timestamps go back before the first frame: cannot make them relative")
    if not keep_direction:
        frames = [replace(f, direction="") for f in frames]
    return write_candump(dst, frames, seconds_width=width, fraction_digits=min(max(digits, 1), 9))


def summary(path: str | Path) -> list[tuple[str, str, str, str, int]]:
    """(topic, schema name, schema encoding, message encoding, count) per channel."""
    from mcap.exceptions import McapError

    fh, reader = open_reader(path)
    try:
        with fh:
            s = reader.get_summary()
    except (McapError, ValueError, EOFError) as exc:
        raise RecordingError(f"{path}: not a readable MCAP file ({exc})") from None
    if s is None:
        raise RecordingError(f"{path}: MCAP file without a summary section (was it closed?)")
    counts = s.statistics.channel_message_counts if s.statistics else {}
    out = []
    for cid, ch in sorted(s.channels.items(), key=lambda kv: kv[1].topic):
        sc = s.schemas.get(ch.schema_id)
        out.append((ch.topic, sc.name if sc else "", sc.encoding if sc else "", ch.message_encoding,
                    counts.get(cid, 0)))
    return out


# ---------------------------------------------------------------- the daemon's recorder

def _wall_ns(msg_ts: float | None) -> int:
    """A received frame's timestamp, or now when the interface gives none or
    one on another clock (more than a day off the wall clock)."""
    now = time.time_ns()
    if msg_ts and abs(msg_ts * 1e9 - now) < 86400e9:
        return int(round(msg_ts * 1e9))
    return now


class _RecordingBus:
    """Wraps the daemon's python-can bus: every frame sent and received is
    handed to the recorder; everything else goes to the real bus."""

    def __init__(self, bus: can.BusABC, recorder: "SessionRecorder", interface: str) -> None:
        self._bus = bus
        self._rec = recorder
        self._iface = interface

    def send(self, msg: can.Message, timeout: Optional[float] = None) -> None:
        self._bus.send(msg, timeout=timeout)
        self._rec.on_can(RawFrame.from_can_message(msg, time.time_ns(), "tx", self._iface))

    def recv(self, timeout: Optional[float] = None) -> Optional[can.Message]:
        msg = self._bus.recv(timeout)
        if msg is not None:
            self._rec.on_can(RawFrame.from_can_message(msg, _wall_ns(msg.timestamp), "rx",
                                                       str(msg.channel or self._iface)))
        return msg

    def __getattr__(self, name: str) -> Any:
        return getattr(self._bus, name)


@dataclass
class RecorderStats:
    counts: dict[str, int] = field(default_factory=dict)
    images_dropped: int = 0
    errors: int = 0


class SessionRecorder:
    """gesture-daemon --record-session: the daemon's thread only queues (a
    reference to the frame, a few numbers); JPEG encoding and all writing
    happen in a writer thread. Camera frames go at most image_hz per second
    of frame time, and one is dropped when the writer still has
    `max_pending_images` to do, so recording never slows detection. CAN
    frames, detections and swipes are never dropped."""

    def __init__(self, path: str | Path, *, node: int, image_hz: float = 10.0, jpeg_quality: int = 80,
                 mirror: bool = False, max_pending_images: int = 2,
                 metadata: Mapping[str, str] | None = None) -> None:
        self.session = McapSession(path, node=node, metadata=metadata)
        self.image_period = 1.0 / image_hz if image_hz > 0 else math.inf
        self.jpeg_quality = int(jpeg_quality)
        self.mirror = mirror
        self.max_pending_images = max_pending_images
        self.stats = RecorderStats()
        self._q: "queue.Queue[Optional[tuple[Callable[..., None], tuple]]]" = queue.Queue()
        self._pending_images = 0
        self._lock = threading.Lock()
        self._last_image_t = -math.inf
        self._thread = threading.Thread(target=self._run, name="mcap-recorder", daemon=True)
        self._thread.start()

    def _put(self, fn: Callable[..., None], *args: Any) -> None:
        self._q.put((fn, args))

    def _run(self) -> None:
        while True:
            item = self._q.get()
            if item is None:
                return
            fn, args = item
            try:
                fn(*args)
            except Exception:  # noqa: BLE001 - a recording problem must not stop the daemon
                self.stats.errors += 1
                if self.stats.errors == 1:
                    log.exception("recording to %s: a message could not be written", self.session.path)

    # ---------------------------------------------------------- hooks
    def wrap_bus_factory(self, factory: Optional[Callable[..., can.BusABC]]) -> Callable[..., can.BusABC]:
        """A bus factory for CanLink that records the whole bus: the receive
        filters are dropped so the Pose and the frames others send reach the
        recording (CanLink ignores what is not its node's)."""
        real = factory or (lambda **kw: can.Bus(**kw))

        def make(**kwargs: Any) -> Any:
            kwargs.pop("can_filters", None)
            bus = real(**kwargs)
            iface = str(kwargs.get("channel") or getattr(bus, "channel", None) or "can0")
            return _RecordingBus(bus, self, iface)

        return make

    def on_can(self, f: RawFrame) -> None:
        self._put(self.session.can_frame, f)

    def on_frame(self, index: int, t: float, frame: Any, candidates: Sequence[Any], pen: Any = None) -> None:
        now = time.time_ns()
        h, w = frame.shape[:2]
        det = {"frame": index, "t": round(t, 4), "width": int(w), "height": int(h),
               "pen": None if pen is None else {"x": round(pen.x, 1), "y": round(pen.y, 1), "track": pen.id,
                                                "vx": round(pen.vx, 1), "vy": round(pen.vy, 1)},
               "candidates": [{"x": round(c.x, 1), "y": round(c.y, 1), "diameter": round(c.diameter, 1),
                               "fill": round(c.fill, 2)} for c in candidates]}
        self._put(self.session.json, TOPIC_DETECTIONS, "swipenav.Detections", now, det)
        if t - self._last_image_t < self.image_period - 1e-9:
            return
        with self._lock:
            if self._pending_images >= self.max_pending_images:
                self.stats.images_dropped += 1
                return
            self._pending_images += 1
        self._last_image_t = t
        self._put(self._image, now, frame, det)

    def _image(self, t_ns: int, frame: Any, det: Mapping[str, Any]) -> None:
        import cv2

        try:
            img = cv2.flip(frame, 1) if self.mirror else frame
            ok, buf = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, self.jpeg_quality])
            if ok:
                self.session.image(t_ns, buf.tobytes(), det)
        finally:
            with self._lock:
                self._pending_images -= 1

    def tap_events(self, chained: Optional[Callable[[dict[str, Any]], None]]) -> Callable[[dict[str, Any]], None]:
        """A JsonOut.tap that records the daemon's events (and passes them on
        to chained, e.g. the console): every one on /daemon/events, swipes on
        /gesture/swipes, the requested w_o (start, then each change) on
        /operator/w_o and the clearance target (auto mode) on /operator/target."""

        def tap(obj: dict[str, Any]) -> None:
            if chained is not None:
                chained(obj)
            self.on_event(obj)

        return tap

    def on_event(self, obj: Mapping[str, Any]) -> None:
        now = time.time_ns()
        ev = dict(obj)
        kind = ev.get("event")
        self._put(self.session.json, TOPIC_EVENTS, "swipenav.DaemonEvent", now, ev)
        if kind == "swipe":
            self._put(self.session.json, TOPIC_SWIPES, "swipenav.Swipe", now, ev)
        elif kind in ("start", "w_o") and "w_o" in ev:
            self._put(self.session.json, TOPIC_W_O, "swipenav.WoRequest", now,
                      {"w_o": ev["w_o"], "previous": ev.get("previous"), "clamped": bool(ev.get("clamped", False)),
                       "sent": bool(ev.get("sent", False)), "source": "initial" if kind == "start" else "swipe"})
        elif kind == "target":
            self._put(self.session.json, TOPIC_TARGET, "swipenav.TargetRequest", now,
                      {"target": ev.get("target"), "previous": ev.get("previous"),
                       "clamped": bool(ev.get("clamped", False)), "sent": bool(ev.get("sent", False))})

    def close(self) -> RecorderStats:
        if self._thread.is_alive():
            self._q.put(None)
            self._thread.join()
        self.session.close()
        self.stats.counts = dict(self.session.counts)
        log.info("recorded %s: %s%s", self.session.path,
                 ", ".join(f"{k} {v}" for k, v in sorted(self.stats.counts.items())) or "nothing",
                 f"; {self.stats.images_dropped} camera frames skipped (writer busy)" if self.stats.images_dropped else "")
        return self.stats


# ---------------------------------------------------------------- CLI: swipenav-mcap

DESCRIPTION = """\
Convert CAN logs between candump -l format and MCAP (the file Foxglove opens),
and list what an MCAP recording holds.

  swipenav-mcap candump2mcap IN.log OUT.mcap   every frame -> /can/frames (raw) and
                                               /can/<Message> (decoded with the DBC),
                                               plus /robot/pose and /map/scene
  swipenav-mcap mcap2candump IN.mcap OUT.log   /can/frames back to candump -l lines
  swipenav-mcap info FILE.mcap                 channels, schemas and message counts

The round trip keeps every frame: timestamps to the nanosecond (candump writes
microseconds), interface names, 11- and 29-bit ids, remote frames and their
length, error frames, CAN FD frames and flags, the raw DLC, and the R/T
direction suffix; a log written in one timestamp layout comes back byte for
byte (lower-case hex comes back upper case)."""

EPILOG = "Exit status: 0 done; 2 bad arguments or an input file that cannot be read (one line on stderr)."


def build_parser() -> argparse.ArgumentParser:
    from .cli import ArgParser, node_id

    ap = ArgParser(prog="swipenav-mcap", description=DESCRIPTION, epilog=EPILOG)
    ap.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    ap.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    sub = ap.add_subparsers(dest="cmd", required=True, parser_class=ArgParser, metavar="COMMAND",
                            help="candump2mcap, mcap2candump or info (each has --help)")
    c = sub.add_parser("candump2mcap", help="candump -l log -> MCAP", description="Convert a candump -l log "
                       "into an MCAP file: /can/frames (raw), /can/<Message> (decoded), /robot/pose and "
                       "/map/scene for one node.")
    c.add_argument("input", type=Path, help="candump -l log (IN.log)")
    c.add_argument("output", type=Path, help="MCAP file to write (OUT.mcap; overwritten)")
    c.add_argument("--node", type=node_id, metavar="N",
                   help="robot node whose Pose, obstacles and goal make /robot/pose and /map/scene "
                        "(default: the node of the first frame the DBC knows)")
    m = sub.add_parser("mcap2candump", help="MCAP -> candump -l log", description="Write the /can/frames "
                       "messages of an MCAP file as a candump -l log (replayable with canplayer or the SIL).")
    m.add_argument("input", type=Path, help="MCAP file (IN.mcap)")
    m.add_argument("output", type=Path, help="candump -l log to write (OUT.log; overwritten)")
    m.add_argument("--only", choices=("tx", "rx"), default="",
                   help="only the frames sent (tx) or received (rx) by the recording side, e.g. a daemon "
                        "session's own frames to replay into the SIL (default: all)")
    m.add_argument("--no-direction", dest="keep_direction", action="store_false",
                   help="leave out the R/T direction suffix (the SIL's --frames reader does not take it)")
    m.add_argument("--relative", action="store_true",
                   help="times in seconds from the first frame written (the SIL runs from t = 0)")
    i = sub.add_parser("info", help="channels, schemas and message counts of an MCAP file")
    i.add_argument("input", type=Path, help="MCAP file")
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    from .cli import setup_logging

    ap = build_parser()
    args = ap.parse_args(list(sys.argv[1:] if argv is None else argv))
    setup_logging(args.verbose)
    try:
        if args.cmd == "candump2mcap":
            counts = candump_to_mcap(args.input, args.output, node=args.node)
            print(f"{args.output}: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))
        elif args.cmd == "mcap2candump":
            n = mcap_to_candump(args.input, args.output, only=args.only, keep_direction=args.keep_direction,
                                relative=args.relative)
            print(f"{args.output}: {n} frames")
        else:
            for topic, schema, senc, menc, n in summary(args.input):
                print(f"{topic:24s} {schema:28s} {senc or '-':11s} {menc:9s} {n}")
    except RecordingError as exc:
        ap.fail(str(exc))  # type: ignore[attr-defined]
    return 0


if __name__ == "__main__":
    sys.exit(main())


def daemon_recorder(cfg: Any, source: str) -> SessionRecorder:
    """The recorder of gesture-daemon --record-session (cfg: a DaemonConfig);
    a file that cannot be written is a UsageError (one line, exit 2)."""
    from .cli import UsageError

    r = cfg.record
    try:
        return SessionRecorder(r.session, node=cfg.can.node, image_hz=r.image_hz, jpeg_quality=r.jpeg_quality,
                               mirror=cfg.capture.mirror,
                               metadata={"source": source, "node": str(cfg.can.node)})
    except RecordingError as exc:
        raise UsageError(f"--record-session {exc}") from None
