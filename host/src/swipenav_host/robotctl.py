"""robotctl: the rest of the swipenav CAN protocol from the command line.

Every frame is encoded with cantools from the project's DBC (protocol.encode)
and checked against the DBC's [min|max] ranges before it is sent. After a
command, robotctl listens briefly (--wait) for the node's CommandReject and
Status: a reject is printed with its reason and the exit status is 1.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import os
import sys
import time
from typing import Any, Callable, Optional, TextIO

import can

from . import __version__, protocol
from .cli import (CAN_HELP, ArgParser, UsageError, add_can_arguments, bus_kwargs, describe_bus,
                  node_id, nonneg_float, positive_float, setup_logging, write_output)

log = logging.getLogger("robotctl")

DESCRIPTION = """\
Send swipenav commands to a robot node and watch its telemetry.

  robotctl goal 5 0                       goal (x_g, y_g) of eq. (8), metres
  robotctl obstacle set 0 box 2.5 0.1 0.25 0.25
  robotctl obstacle set 1 circle 1 -1 0.3
  robotctl obstacle remove 1 | robotctl obstacle clear
  robotctl weights --w-o 0.2 [--w-g 40]   eq. (10) weights
  robotctl start [--mode paper|practical|keep] | stop | reset
  robotctl heartbeat --count 20           operator heartbeats at --rate Hz
  robotctl monitor [--json] [--duration S] decoded live telemetry
  robotctl dbc --node 3 -o node3.dbc      the DBC with node 3's frame ids
"""

EPILOG = CAN_HELP + """

Exit status: 0 sent (and not rejected within --wait); 1 rejected by the robot
or the bus failed; 2 bad option or value (one line naming it and the expected
form)."""


def _number(name: str, lo: float, hi: float, unit: str = "") -> Callable[[str], float]:
    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} {text!r}: expected a number {lo:g}..{hi:g}{unit}") from None
        if not (lo <= v <= hi) or math.isnan(v):
            raise argparse.ArgumentTypeError(f"{name} {text}: expected a number {lo:g}..{hi:g}{unit} (the DBC's range)")
        return v
    parse.__name__ = name
    return parse


def _index(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"index {text!r}: expected an obstacle index 0..31") from None
    if not 0 <= v <= 31:
        raise argparse.ArgumentTypeError(f"index {v}: expected an obstacle index 0..31")
    return v


coord = _number("coordinate", -30.0, 30.0, " m")
half = _number("size", 0.0, 4.0, " m")


def build_parser() -> ArgParser:
    ap = ArgParser(prog="robotctl", description=DESCRIPTION, epilog=EPILOG)
    ap.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    add_can_arguments(ap)
    ap.add_argument("--wait", type=nonneg_float, default=0.3, metavar="S",
                    help="after a command, listen S seconds for a CommandReject / Status from the node "
                         "(default 0.3; 0: do not wait)")
    ap.add_argument("--json", action="store_true", help="print results and telemetry as one JSON object per line")
    ap.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    sub = ap.add_subparsers(dest="cmd", metavar="COMMAND", parser_class=ArgParser,
                            help="what to send (robotctl COMMAND --help for its arguments)")
    sub.required = True

    p = sub.add_parser("goal", help="set the goal position (SetGoal)", description="SetGoal: goal (x_g, y_g) of eq. (8) in the odometry frame, metres, each -30..30.")
    p.add_argument("x", type=coord, help="goal x in metres (-30..30)")
    p.add_argument("y", type=coord, help="goal y in metres (-30..30)")

    p = sub.add_parser("obstacle", help="edit the obstacle table (ObstacleSet / ObstacleRemove)",
                       description="Edit the robot's obstacle table (32 entries, index 0..31).")
    osub = p.add_subparsers(dest="ocmd", metavar="ACTION", parser_class=ArgParser,
                            help="set, remove or clear")
    osub.required = True
    q = osub.add_parser("set", help="write an entry: circle X Y R or box X Y HALF_X HALF_Y",
                        description="ObstacleSet: circle centre (X, Y) radius R, or axis-aligned box centre (X, Y) "
                                    "with half sizes HALF_X, HALF_Y; metres (centre -30..30, sizes 0..4).")
    q.add_argument("index", type=_index, help="table index 0..31")
    q.add_argument("shape", choices=("circle", "box"), help="circle or box")
    q.add_argument("x", type=coord, help="centre x, m")
    q.add_argument("y", type=coord, help="centre y, m")
    q.add_argument("size", type=half, nargs="+", metavar="SIZE",
                   help="circle: the radius; box: half_x half_y (m, 0..4)")
    q = osub.add_parser("remove", help="remove an entry", description="ObstacleRemove of one index (removing an empty entry is rejected).")
    q.add_argument("index", type=_index, help="table index 0..31")
    osub.add_parser("clear", help="remove every entry", description="ObstacleRemove with all = 1.")

    p = sub.add_parser("weights", help="set w_o and/or w_g (SetWeights)",
                       description="SetWeights: the potential weights of eq. (10); only those given change.")
    p.add_argument("--w-o", type=_number("w_o", 0.0, 50.0), metavar="W", help="repulsive weight w_o, 0..50")
    p.add_argument("--w-g", type=_number("w_g", 0.01, 500.0), metavar="W", help="attractive weight w_g, 0.01..500")

    p = sub.add_parser("start", help="start driving to the goal (Command start)",
                       description="Command start, with the follow mode: paper (v = K_q, eq. 16), practical (slow "
                                   "down near the goal) or keep (the current one).")
    p.add_argument("--mode", choices=("keep", "paper", "practical"), default="keep", help="follow mode (default keep)")
    sub.add_parser("stop", help="stop (Command stop)", description="Command stop.")
    sub.add_parser("reset", help="stop, pose to 0, weights to defaults, faults cleared (Command reset)",
                   description="Command reset: stop, pose to 0, weights to defaults, faults cleared.")

    p = sub.add_parser("heartbeat", help="send operator heartbeats",
                       description="Operator Heartbeat frames at --rate Hz (the robot times out after 500 ms).")
    p.add_argument("--rate", type=positive_float, default=10.0, help="Hz (default 10)")
    p.add_argument("--count", type=int, default=0, help="frames to send (default 0: until Ctrl-C)")

    p = sub.add_parser("monitor", help="print the node's decoded telemetry",
                       description="Print every frame of the node decoded with the DBC (Status, Pose, Velocity, "
                                   "CommandReject, BusHealth and the operator's commands).")
    p.add_argument("--duration", type=nonneg_float, default=0.0, metavar="S", help="stop after S seconds (0: until Ctrl-C)")
    p.add_argument("--count", type=int, default=0, metavar="N", help="stop after N frames (0: no limit)")
    p.add_argument("--messages", metavar="LIST", help="only these messages, e.g. Status,Pose")
    p.add_argument("--all-nodes", action="store_true", help="frames of every node, not only --node")

    p = sub.add_parser("dbc", help="write the DBC with a node's frame ids (for cantools decode / monitor)",
                       description="Write the project's DBC with the bus ids of node --node, for "
                                   "`cantools decode` or `cantools monitor`.")
    p.add_argument("-o", "--output", metavar="FILE", help="output file (default: stdout)")

    # --node is also accepted after the command (robotctl dbc --node 3):
    # SUPPRESS keeps the top-level value unless it is given here.
    def allow_node(parser: argparse.ArgumentParser) -> None:
        parser.add_argument("--node", type=node_id, default=argparse.SUPPRESS, metavar="N",
                            help="robot node id 0..63 (same as before the command)")

    for name, parser in sub.choices.items():
        allow_node(parser)
        if name == "obstacle":
            for nested in osub.choices.values():
                allow_node(nested)
    return ap


def _frames(args: argparse.Namespace, node: int) -> list[can.Message]:
    c = args.cmd
    if c == "goal":
        return [protocol.encode(node, "SetGoal", {"goal_x": args.x, "goal_y": args.y})]
    if c == "obstacle":
        if args.ocmd == "set":
            if args.shape == "circle":
                if len(args.size) != 1:
                    raise UsageError(f"obstacle set circle: got {len(args.size)} sizes, expected one radius R")
                hx, hy, shape = args.size[0], 0.0, 0
            else:
                if len(args.size) != 2:
                    raise UsageError(f"obstacle set box: got {len(args.size)} sizes, expected HALF_X HALF_Y")
                hx, hy, shape = args.size[0], args.size[1], 1
            return [protocol.encode(node, "ObstacleSet", {"index": args.index, "shape": shape, "x": args.x,
                                                           "y": args.y, "half_x": hx, "half_y": hy})]
        if args.ocmd == "remove":
            return [protocol.encode(node, "ObstacleRemove", {"index": args.index, "all": 0})]
        return [protocol.encode(node, "ObstacleRemove", {"index": 0, "all": 1})]
    if c == "weights":
        if args.w_o is None and args.w_g is None:
            raise UsageError("weights: give --w-o W and/or --w-g W")
        return [protocol.encode(node, "SetWeights", {
            "w_o": args.w_o if args.w_o is not None else 0.0,
            "w_g": args.w_g if args.w_g is not None else 0.01,
            "set_w_o": int(args.w_o is not None), "set_w_g": int(args.w_g is not None)})]
    if c == "start":
        return [protocol.encode(node, "Command", {"command": 1, "follow_mode": {"keep": 0, "paper": 1, "practical": 2}[args.mode]})]
    if c == "stop":
        return [protocol.encode(node, "Command", {"command": 2, "follow_mode": 0})]
    if c == "reset":
        return [protocol.encode(node, "Command", {"command": 3, "follow_mode": 0})]
    raise AssertionError(c)


def _plain(v: Any) -> Any:
    if isinstance(v, (int, float, str, bool)) or v is None:
        return v
    return str(v)


def _fmt(d: protocol.Decoded) -> str:
    return f"node {d.node_id} {d.name}: " + " ".join(
        f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in d.signals.items())


class Session:
    def __init__(self, args: argparse.Namespace, out: TextIO, bus_factory: Callable[..., can.BusABC] | None) -> None:
        self.args = args
        self.out = out
        self.node = args.node if args.node is not None else 0
        self.kw = bus_kwargs(args.interface, args.channel, args.bitrate)
        self.factory = bus_factory or (lambda **kw: can.Bus(**kw))

    def emit(self, obj: dict[str, Any], text: str) -> None:
        self.out.write((json.dumps(obj, separators=(",", ":")) if self.args.json else text) + "\n")
        self.out.flush()

    def open(self) -> can.BusABC:
        try:
            return self.factory(**self.kw)
        except (can.CanError, OSError, ValueError, ImportError) as exc:
            hint = ("" if "interface" in self.kw or "CAN_INTERFACE" in os.environ else
                    " (no CAN interface configured: pass --interface/--channel, set CAN_INTERFACE/CAN_CHANNEL "
                    "or write a python-can config file such as ~/.canrc)")
            raise BusFailure(f"CAN {describe_bus(self.kw)}: cannot open the bus: {exc}{hint}") from None

    def send(self, bus: can.BusABC, msg: can.Message) -> None:
        try:
            bus.send(msg, timeout=0.5)
        except (can.CanError, OSError) as exc:
            raise BusFailure(f"CAN {describe_bus(self.kw)}: send failed: {exc}") from None

    def command(self, frames: list[can.Message]) -> int:
        bus = self.open()
        try:
            for f in frames:
                self.send(bus, f)
                d = protocol.decode(f, decode_choices=True)
                assert d is not None
                self.emit({"event": "sent", "node": self.node, "message": d.name, "id": f.arbitration_id,
                           "data": f.data.hex(), "signals": {k: _plain(v) for k, v in d.signals.items()}},
                          f"sent {_fmt(d)} (id {f.arbitration_id:#05x} data {f.data.hex()})")
            cmd_ids = {protocol.split_can_id(f.arbitration_id)[1] for f in frames}
            status = 0
            end = time.monotonic() + self.args.wait
            while self.args.wait > 0:
                left = end - time.monotonic()
                if left <= 0:
                    break
                msg = bus.recv(timeout=left)
                if msg is None:
                    break
                try:
                    d = protocol.decode(msg, decode_choices=True)
                except protocol.ProtocolError:
                    continue
                if d is None or d.node_id != self.node:
                    continue
                if d.name == "CommandReject" and int(d.signals["rejected_id"]) in cmd_ids:
                    rid = int(d.signals["rejected_id"])
                    name = protocol.load_database().get_message_by_frame_id(rid).name
                    self.emit({"event": "reject", "node": self.node, "message": name,
                               **{k: _plain(v) for k, v in d.signals.items()}},
                              f"REJECTED by node {self.node}: {name}: reason {d.signals['reason']} "
                              f"(signal {d.signals['signal']}, length {d.signals['length']})")
                    status = 1
                elif d.name == "Status":
                    self.emit({"event": "status", "node": self.node, "signals": {k: _plain(v) for k, v in d.signals.items()}},
                              _fmt(d))
                    break
            return status
        finally:
            bus.shutdown()

    def heartbeat(self) -> int:
        bus = self.open()
        try:
            n = 0
            period = 1.0 / self.args.rate
            nxt = time.monotonic()
            while not self.args.count or n < self.args.count:
                self.send(bus, protocol.encode(self.node, "Heartbeat", {"counter": n & 0xFF}))
                n += 1
                nxt += period
                time.sleep(max(0.0, nxt - time.monotonic()))
            self.emit({"event": "heartbeats", "node": self.node, "count": n}, f"sent {n} heartbeats to node {self.node}")
            return 0
        finally:
            bus.shutdown()

    def monitor(self) -> int:
        a = self.args
        wanted: Optional[set[str]] = None
        if a.messages:
            wanted = {m.strip() for m in a.messages.split(",") if m.strip()}
            known = {m.name for m in protocol.load_database().messages}
            bad = wanted - known
            if bad:
                raise UsageError(f"--messages {','.join(sorted(bad))}: expected DBC message names: {', '.join(sorted(known))}")
        bus = self.open()
        n = 0
        t0 = time.monotonic()
        try:
            while True:
                left = a.duration - (time.monotonic() - t0) if a.duration else 0.5
                if a.duration and left <= 0:
                    break
                try:
                    msg = bus.recv(timeout=min(left, 0.5))
                except (can.CanError, OSError) as exc:
                    raise BusFailure(f"CAN {describe_bus(self.kw)}: receive failed: {exc}") from None
                if msg is None:
                    continue
                try:
                    d = protocol.decode(msg, decode_choices=True)
                except protocol.ProtocolError as exc:
                    log.warning("%s", exc)
                    continue
                if d is None or (not a.all_nodes and d.node_id != self.node):
                    continue
                if wanted is not None and d.name not in wanted:
                    continue
                self.emit({"t": round(msg.timestamp, 6), "node": d.node_id, "message": d.name,
                           "signals": {k: _plain(v) for k, v in d.signals.items()}},
                          f"{msg.timestamp:.3f} {_fmt(d)}")
                n += 1
                if a.count and n >= a.count:
                    break
        except KeyboardInterrupt:
            pass
        finally:
            bus.shutdown()
        return 0


class BusFailure(Exception):
    pass


def main(argv: list[str] | None = None, *, bus_factory: Callable[..., can.BusABC] | None = None,
         stdout: TextIO | None = None) -> int:
    ap = build_parser()
    args = ap.parse_args(argv)
    setup_logging(args.verbose)
    out = stdout or sys.stdout
    try:
        if args.cmd == "dbc":
            node = args.node if args.node is not None else 0
            text = protocol.database_for_node(node).as_dbc_string()
            write_output(args.output, text, out)
            return 0
        s = Session(args, out, bus_factory)
        if args.cmd == "heartbeat":
            if args.count < 0:
                raise UsageError(f"--count {args.count}: expected an integer >= 0")
            return s.heartbeat()
        if args.cmd == "monitor":
            if args.count < 0:
                raise UsageError(f"--count {args.count}: expected an integer >= 0")
            return s.monitor()
        return s.command(_frames(args, s.node))
    except (UsageError, protocol.ProtocolError) as exc:
        ap.fail(str(exc))
    except BusFailure as exc:
        log.error("%s", exc)
        return 1
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
