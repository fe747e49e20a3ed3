# SPDX-License-Identifier: MIT
"""The keyed robot's receive rules of docs/security.md ("Receiving") for the
float reference model: which command frames reach the command handler.

Written from the spec, independently of the firmware (auth.c) and of the
host's signer (swipenav_host.secoc): the MAC is computed here with the
``cryptography`` package's AES-CMAC, so a golden run SIL vs reference also
checks that the compiler's Authenticators are what the robot verifies.

One slot holds a command frame of this node until its Authenticator (id 8)
comes; a verified one with a freshness value above the last accepted is
released to the handler, anything else is counted as an auth reject by
reason and dropped. Other frames pass through unchanged (the handler ignores
what is not its own). There is no persistent store here: the reservation R
of the spec never fails, so auth_store_failed does not occur.
"""

from __future__ import annotations

from collections import Counter

import can
from cryptography.hazmat.primitives.ciphers import algorithms
from cryptography.hazmat.primitives.cmac import CMAC

from swipenav_host import protocol

AUTH_HOLD_TICKS = 20  # a held command waits at most this many 1 ms ticks
AUTHENTICATED = ("SetWeights", "SetGoal", "ObstacleSet", "ObstacleRemove", "Command", "Heartbeat", "SetNavParams")
_F_BITS = 24
_F_MAX = (1 << 32) - 1


def mac4(key: bytes, node_id: int, command_id: int, data: bytes, freshness: int) -> bytes:
    """T[0..3] of AES-128-CMAC over node || id || dlc || data || F (big-endian)."""
    c = CMAC(algorithms.AES(key))
    c.update(bytes([node_id, command_id, len(data)]) + bytes(data) + freshness.to_bytes(4, "big"))
    return c.finalize()[:4]


def rebuild_freshness(low24: int, last: int) -> int:
    """The F with F mod 2^24 = low24 and last - 2^23 <= F < last + 2^23 (may
    fall outside 0..2^32-1, which the caller rejects)."""
    bottom = last - (1 << (_F_BITS - 1))
    return bottom + ((low24 - bottom) % (1 << _F_BITS))


class AuthReceiver:
    def __init__(self, key: bytes, node_id: int) -> None:
        if len(key) != 16:
            raise ValueError("an AES-128 key has 16 bytes")
        self.key, self.node_id = key, node_id
        self.last = 0
        self.held: tuple[can.Message, int] | None = None  # (frame, tick it arrived)
        self.rejects: Counter[str] = Counter()
        self._commands = frozenset(protocol.message(n).frame_id for n in AUTHENTICATED)
        self._auth_id = protocol.message("Authenticator").frame_id

    def receive(self, frame: can.Message, tick: int) -> can.Message | None:
        """The frame for the command handler, or None (held or rejected)."""
        if frame.is_extended_id or frame.is_remote_frame or frame.is_error_frame:
            return frame
        node, cmd = protocol.split_can_id(frame.arbitration_id)
        if node != self.node_id:
            return frame
        if cmd in self._commands:
            if self.held is not None:
                self.rejects["auth_missing"] += 1
            self.held = (frame, tick)
            return None
        if cmd != self._auth_id:
            return frame
        held, self.held = self.held, None
        d = bytes(frame.data)
        if held is None or len(d) != 8:
            self.rejects["auth_missing"] += 1
            return None
        command = held[0]
        _n, held_id = protocol.split_can_id(command.arbitration_id)
        if d[0] & 0x1F != held_id or d[0] >> 5 != 0:
            self.rejects["auth_missing"] += 1
            return None
        f = rebuild_freshness(int.from_bytes(d[1:4], "little"), self.last)
        if not 0 <= f <= _F_MAX or mac4(self.key, self.node_id, held_id, bytes(command.data), f) != d[4:8]:
            self.rejects["auth_bad_mac"] += 1
            return None
        if f <= self.last:
            self.rejects["auth_replayed" if f == self.last else "auth_stale"] += 1
            return None
        self.last = f
        return command

    def tick(self, tick: int) -> None:
        """Robot tick: a command held for AUTH_HOLD_TICKS ticks, the tick it
        arrived in the first, is rejected (at tick arrival + 19)."""
        if self.held is not None and tick - self.held[1] + 1 >= AUTH_HOLD_TICKS:
            self.held = None
            self.rejects["auth_missing"] += 1
