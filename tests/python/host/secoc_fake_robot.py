# SPDX-License-Identifier: MIT
"""A scripted robot on python-can's virtual bus that receives commands as
docs/security.md "Receiving (robot)" says, verifying Authenticators with
secoc.py: the held slot, the 20 ms hold, the 24-bit freshness rebuild,
replayed / stale / bad-MAC rejects that change nothing, the reservation
store that survives restart(), AuthSyncRequest answers, Status.auth_open.

The real firmware is tested against the same rules over vcan in the e2e
suite (tests/python/e2e/test_e2e_auth.py); this double lets the host tests
run without the SIL."""

from __future__ import annotations

import threading
import time
from pathlib import Path
from typing import Any, Optional

import can
import cantools

from swipenav_host import protocol, secoc

DBC_FILE = Path(__file__).resolve().parents[3] / "protocol" / "swipenav.dbc"
HOLD_S = 0.020  # the robot's 20 ticks of 1 ms
RESERVE = 1024
REASONS = {"auth_missing": 7, "auth_bad_mac": 8, "auth_replayed": 9, "auth_stale": 10, "auth_store_failed": 11}


class KeyedRobot:
    def __init__(self, channel: str, node: int = 0, key: Optional[bytes] = None, *,
                 store: Optional[dict[str, int]] = None, sync_key: Optional[bytes] = None) -> None:
        self.db = cantools.database.load_file(str(DBC_FILE))
        self.node = node
        self.key = key
        self.sync_key = sync_key if sync_key is not None else key  # a robot whose AuthSync lies (tests)
        self.store = store if store is not None else {}  # the persistent reservation, shared across restarts
        self.lock = threading.Lock()
        self.bus = can.Bus(interface="virtual", channel=channel)
        self.jump_after_sync = 0  # once: another sender's commands between our AuthSync and the host's command
        self._boot()
        self.accepted: list[tuple[str, dict[str, Any]]] = []  # applied commands, in order
        self.auth_rejects: list[tuple[int, str]] = []  # (rejected_id, reason)
        self.sync_requests = 0
        self.w_o = 1.0
        self.goal = (0.0, 0.0)
        self.state = 0
        self.heartbeats = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    # ---------------------------------------------------------------- helpers
    def _boot(self) -> None:
        self.last = self.reserved = self.store.get("R", 0)
        self.held: Optional[tuple[float, can.Message]] = None

    def _id(self, name: str) -> int:
        return (self.node << 5) | self.db.get_message_by_name(name).frame_id

    def _send(self, name: str, data: bytes) -> None:
        self.bus.send(can.Message(arbitration_id=self._id(name), data=data, is_extended_id=False))

    def _reject(self, rid: int, reason: int, length: int) -> None:
        self._send("CommandReject", self.db.get_message_by_name("CommandReject").encode(
            {"rejected_id": rid, "reason": reason, "signal": 255, "length": length}))

    def _auth_reject(self, rid: int, reason: str, length: int) -> None:
        self.auth_rejects.append((rid, reason))
        self._reject(rid, REASONS[reason], length)

    def status(self) -> None:
        self._send("Status", self.db.get_message_by_name("Status").encode({
            "state": self.state, "follow_mode": 1, "heartbeat_ok": int(self.heartbeats > 0), "watchdog_armed": 0,
            "w_o": self.w_o, "obstacle_count": 0, "unreachable_reason": 0, "fault_heartbeat_lost": 0,
            "fault_can_error": 0, "fault_can_bus_off": 0, "fault_rx_overflow": 0, "fault_drive_saturated": 0,
            "fault_stalled": 0, "fault_watchdog_reset": 0, "auth_open": int(self.key is None),
            "reject_count": len(self.auth_rejects) & 0xFF, "w_g": 40.0}))

    def firmware_info(self) -> None:
        self._send("FirmwareInfo", self.db.get_message_by_name("FirmwareInfo").encode({
            "dbc_hash": protocol.fingerprint(self.db), "version_major": 0, "version_minor": 3,
            "version_patch": 0, "build_id": 0}))

    def restart(self) -> None:
        """A reset: last = the stored reservation, the held slot empty, w_o
        and state back to their defaults, a FirmwareInfo."""
        with self.lock:
            self._boot()
            self.w_o, self.state = 1.0, 0
        self.firmware_info()

    # ---------------------------------------------------------------- rx
    def _apply(self, msg: can.Message) -> None:
        cid = msg.arbitration_id & 0x1F
        m = self.db.get_message_by_frame_id(cid)
        if len(msg.data) != m.length:
            self._reject(cid, 1, len(msg.data))
            return
        sig = m.decode(bytes(msg.data), decode_choices=False)
        self.accepted.append((m.name, sig))
        if m.name == "SetWeights" and sig["set_w_o"]:
            self.w_o = round(sig["w_o"], 3)
        elif m.name == "SetGoal":
            self.goal = (sig["goal_x"], sig["goal_y"])
        elif m.name == "Heartbeat":
            self.heartbeats += 1
        elif m.name == "Command":
            if sig["command"] == 1:
                self.state = 1
            elif sig["command"] == 4:
                self.firmware_info()
            else:
                self.state = 3 if sig["command"] == 2 else 0
        self.status()

    def _authenticator(self, msg: can.Message) -> None:
        held, self.held = self.held, None
        d = bytes(msg.data)
        rid = (held[1].arbitration_id & 0x1F) if held else secoc.AUTHENTICATOR_ID
        if held is None or len(d) != 8 or (d[0] & 0x1F) != rid or d[0] >> 5:
            self._auth_reject(rid, "auth_missing", len(held[1].data) if held else len(d))
            return
        cmd = held[1]
        wire = int.from_bytes(d[1:4], "little")
        diff = (wire - (self.last & 0xFFFFFF)) % (1 << 24)
        if diff > 1 << 23:
            diff -= 1 << 24
        f = self.last + diff
        if not 0 <= f <= secoc.FRESHNESS_MAX or d[4:] != secoc.command_mac(
                self.key, self.node, rid, bytes(cmd.data), f):
            self._auth_reject(rid, "auth_bad_mac", len(cmd.data))
            return
        if f <= self.last:
            self._auth_reject(rid, "auth_replayed" if f == self.last else "auth_stale", len(cmd.data))
            return
        if f > self.reserved:
            self.reserved = self.store["R"] = f + RESERVE
        self.last = f
        self._apply(cmd)

    def _sync(self, msg: can.Message) -> None:
        self.sync_requests += 1
        if self.key is None:
            self._send("AuthSync", bytes(8))
            return
        assert self.sync_key is not None
        self._send("AuthSync", secoc.sync_data(self.sync_key, self.node, bytes(msg.data), self.last))
        self.last += self.jump_after_sync
        self.jump_after_sync = 0

    def _frame(self, msg: can.Message, now: float) -> None:
        if msg.is_extended_id or (msg.arbitration_id >> 5) != self.node:
            return
        cid = msg.arbitration_id & 0x1F
        if cid == secoc.SYNC_REQUEST_ID and len(msg.data) == 4:
            self._sync(msg)
        elif cid in secoc.AUTHENTICATED_COMMAND_IDS:
            if self.key is None:
                self._apply(msg)
                return
            if self.held is not None:
                old = self.held[1]
                self._auth_reject(old.arbitration_id & 0x1F, "auth_missing", len(old.data))
            self.held = (now, msg)
        elif cid == secoc.AUTHENTICATOR_ID and self.key is not None:
            self._authenticator(msg)

    def _run(self) -> None:
        next_status = time.monotonic()
        while not self._stop.is_set():
            msg = self.bus.recv(timeout=0.002)
            now = time.monotonic()
            with self.lock:
                if msg is not None:
                    self._frame(msg, now)
                if self.held is not None and now - self.held[0] > HOLD_S:
                    old = self.held[1]
                    self.held = None
                    self._auth_reject(old.arbitration_id & 0x1F, "auth_missing", len(old.data))
                if now >= next_status:
                    self.status()
                    next_status = now + 0.1

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2)
        self.bus.shutdown()
