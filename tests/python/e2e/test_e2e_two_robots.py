# SPDX-License-Identifier: MIT
"""Two robots with different node ids on one vcan0: each obeys only the
frames with its own node id (the upper 6 bits of the 11-bit id), and so does
the robotctl CLI addressing one of them."""

from __future__ import annotations

import io
import math
import time
from typing import Any

from swipenav_host import robotctl

from e2e_support import IFACE, Recorder, SilFactory, node_filters, assert_firmware_kept_time, stop_all, wait_alive

A, B = 3, 4
SPEED = 2.0


def test_e2e_two_robots_on_one_bus_obey_only_their_own_frames(sils: SilFactory, recorder_factory: Any) -> None:
    rec: Recorder = recorder_factory(node_filters(A, B, names=("Status", "CommandReject")))
    ra, rb = sils.start(A, speed=SPEED), sils.start(B, speed=SPEED)
    for n in (A, B):
        wait_alive(rec, n)
    rec.send(A, "SetWeights", w_o=0.5, w_g=40.0, set_w_o=1, set_w_g=0)
    rec.send(B, "SetWeights", w_o=3.25, w_g=20.0, set_w_o=1, set_w_g=1)
    rec.send(A, "SetGoal", goal_x=0.8, goal_y=-0.3)
    # B gets a goal too, but only A is started (through the robotctl CLI).
    rec.send(B, "SetGoal", goal_x=-1.0, goal_y=1.0)
    rec.wait_for("both weights applied",
                 lambda: (lambda a, b: a and b and abs(a["w_o"] - 0.5) < 5e-4 and abs(b["w_o"] - 3.25) < 5e-4)(
                     rec.latest(A, "Status"), rec.latest(B, "Status")))
    # robotctl's own main(), in this process (a second Python start-up costs
    # seconds on an emulated CPU), on the real bus.
    assert robotctl.main(["--interface", "socketcan", "--channel", IFACE, "--node", str(A), "--wait", "0",
                          "start", "--mode", "practical"], stdout=io.StringIO()) == 0
    rec.wait_for("robot A at its goal", lambda: (rec.latest(A, "Status") or {}).get("state") == 2, timeout=120)
    time.sleep(0.2)
    sa, sb = stop_all([ra, rb])
    ta, tb = ra.trace(), rb.trace()

    a, b = rec.latest(A, "Status"), rec.latest(B, "Status")
    assert (round(a["w_o"], 3), round(a["w_g"], 2)) == (0.5, 40.0)
    assert (round(b["w_o"], 3), round(b["w_g"], 2)) == (3.25, 20.0)
    assert b["state"] == 0, "robot B started on a command for A"
    assert math.hypot(ta[-1]["x_true_m"] - 0.8, ta[-1]["y_true_m"] + 0.3) < 0.03
    assert max(abs(r["x_true_m"]) + abs(r["y_true_m"]) for r in tb) == 0.0, "robot B moved"
    # Neither saw a frame of the other (kernel filter) nor rejected anything.
    # A: SetWeights, SetGoal, and robotctl's Command info (its protocol
    # check) and Command start.
    assert sa["rx_frames"] == 4 and sb["rx_frames"] == 2, (sa, sb)
    assert not rec.frames(A, "CommandReject") and not rec.frames(B, "CommandReject")
    for st in (sa, sb):
        assert_firmware_kept_time(st)
