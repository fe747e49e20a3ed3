# SPDX-License-Identifier: MIT
"""The host's SJA1000 controller goes down under a running robot, and comes back.

Robot (swipenav-sil-can, node 1) on can0, the host on can1 of
`tools/vcan-vm/run --sja1000`: the host heartbeats at 20 Hz and has set
w_o = 0.4. Then `ip link set can1 down` for 1.5 s (robot time: speed 1), and
`ip link set can1 up`.

On a real bus the robot would now be alone: each of its frames would get no
ACK, its TEC would climb by 8 per attempt to error passive (128; an ACK error
in error passive does not raise it further, ISO 11898-1), the driver would
report it (error frames, `ip -details` berr-counter) and BusHealth and
Status.fault_can_error would say so. QEMU 7.2's SJA1000 model does not do
that: a transmit request hands the frame to the emulated bus and completes
at once, whether anyone receives it or not, no error interrupt is ever
raised, and the error counter registers (TXERR/RXERR) read 0. So this test
asserts what really happens in this VM, through the real driver, and fails
(and must then be changed to the real-bus expectation) the day QEMU models
acknowledgement:

- the host's kernel refuses its heartbeats while can1 is down (ENETDOWN,
  also reported once to its receiving sockets),
  and the robot's watchdog reverts w_o and reports the loss (seen on can0);
- the robot's controller keeps completing transmissions (its TX echo and the
  kernel's tx_packets on can0), none of which reach can1 while it is down;
- the driver reports no error: state ERROR-ACTIVE, berr-counter 0/0, no
  error frame to the robot, BusHealth 0 and fault_can_error 0 before,
  during and after, and the SIL's rtnetlink view agrees with `ip -details`;
- after `ip link set can1 up` the robot's frames reach the host again, the
  heartbeats are accepted again (heartbeat_ok) and w_o can be set again.
"""

from __future__ import annotations

import threading
import time
from typing import Any

import can

from e2e_support import (Recorder, SilFactory, can_link, ip_link_set, node_filters, robot_config_number,
                         wait_alive)

NODE = 1
OUTAGE_S = 1.5
W_O = 0.4


def berr(link: dict[str, Any]) -> tuple[str, int, int]:
    d = link["linkinfo"]["info_data"]
    return d["state"], int(d["berr_counter"]["tx"]), int(d["berr_counter"]["rx"])


class Heartbeater:
    """Heartbeat at 20 Hz on the host's bus; counts what the kernel refused."""

    def __init__(self, rec: Recorder) -> None:
        self.rec = rec
        self.sent = 0
        self.refused: list[str] = []
        self._stop = threading.Event()
        self._t = threading.Thread(target=self._run, name="heartbeater", daemon=True)
        self._t.start()

    def _run(self) -> None:
        n = 0
        while not self._stop.wait(0.05):
            try:
                self.rec.send(NODE, "Heartbeat", counter=n & 0xFF)
                self.sent += 1
            except (can.CanError, OSError) as exc:
                self.refused.append(str(exc))
            n += 1

    def stop(self) -> None:
        self._stop.set()
        self._t.join(5)


def test_e2e_sja1000_host_controller_down_and_up_under_a_running_robot(
        sja1000_pair: tuple[str, str], tmp_path: Any) -> None:
    robot_iface, host_iface = sja1000_pair
    factory = SilFactory(tmp_path)
    names = ("Status", "BusHealth")
    host = Recorder(host_iface, node_filters(NODE, names=names))
    # On the robot's side: its own frames as the driver echoes them once the
    # controller reports them sent.
    robot_side = Recorder(robot_iface, node_filters(NODE, names=names))
    hb: Heartbeater | None = None
    default_w_o = robot_config_number("ROBOT_CFG_W_O")
    timeout_s = robot_config_number("ROBOT_CFG_HEARTBEAT_TIMEOUT_MS") / 1000.0
    health_period_s = robot_config_number("ROBOT_CFG_BUS_HEALTH_PERIOD_MS") / 1000.0
    try:
        robot = factory.start(NODE, speed=1.0, duration=60.0, interface=robot_iface)
        wait_alive(host, NODE)
        hb = Heartbeater(host)
        host.send(NODE, "SetWeights", w_o=W_O, w_g=robot_config_number("ROBOT_CFG_W_G"), set_w_o=1, set_w_g=0)
        host.wait_for("w_o 0.4 with heartbeats", lambda: (lambda s: s and s["heartbeat_ok"] == 1 and
                                                          abs(s["w_o"] - W_O) < 5e-4)(host.latest(NODE, "Status")))
        t_ok = time.time()
        host.wait_for("a BusHealth", lambda: host.latest(NODE, "BusHealth", since=t_ok), timeout=10 + 2 * health_period_s)
        before = {i: can_link(i) for i in (robot_iface, host_iface)}
        assert berr(before[robot_iface]) == ("ERROR-ACTIVE", 0, 0)

        refused_before = len(hb.refused)
        ip_link_set(host_iface, "down")
        t_down = time.time()
        time.sleep(OUTAGE_S)
        during = can_link(robot_iface)
        t_up_req = time.time()
        ip_link_set(host_iface, "up")
        t_up = time.time()
        host.wait_for("the robot's Status on the host again", lambda: host.latest(NODE, "Status", since=t_up))
        host.wait_for("heartbeat_ok again", lambda: (host.latest(NODE, "Status", since=t_up) or {}).get(
            "heartbeat_ok") == 1)
        host.send(NODE, "SetWeights", w_o=W_O, w_g=robot_config_number("ROBOT_CFG_W_G"), set_w_o=1, set_w_g=0)
        t_set = time.time()
        host.wait_for("w_o set again", lambda: abs((host.latest(NODE, "Status", since=t_set) or {}).get(
            "w_o", -1.0) - W_O) < 5e-4)
        host.wait_for("a BusHealth after the outage", lambda: host.latest(NODE, "BusHealth", since=t_up),
                      timeout=10 + 2 * health_period_s)
        after = can_link(robot_iface)
        hb.stop()
        stats = robot.stop()
    finally:
        if hb is not None:
            hb.stop()
        factory.cleanup()
        host.close()
        robot_side.close()
        if "UP" not in can_link(host_iface).get("flags", []):
            ip_link_set(host_iface, "up")  # leave the pair as the runner made it

    # The host's controller was really down: its kernel refused the heartbeats.
    refused = hb.refused[refused_before:]
    assert len(refused) >= 10 and all("Network is down" in r for r in refused), refused[:3]
    assert any(t_down - 0.5 < t < t_up for t in host.net_down), (host.net_down, t_down, t_up)
    # Nothing of the robot reached the host's sockets while can1 was down.
    gap = [f for f in host.frames(NODE) if t_down + 0.01 < f.t < t_up_req]
    assert gap == [], gap[:3]
    # The robot went on transmitting: its controller completed every frame
    # (QEMU asks for no ACK), the echo came back on can0 during the outage.
    echoed = robot_side.decoded(NODE, "Status", since=t_down + 0.01)
    echoed = [(t, s) for t, s in echoed if t < t_up_req]
    assert len(echoed) >= 5, len(echoed)
    tx_during = int(during["stats64"]["tx"]["packets"]) - int(before[robot_iface]["stats64"]["tx"]["packets"])
    assert tx_during >= 50, tx_during  # Status, Pose, Velocity... for 1.5 s of robot time
    # ... and noticed the operator was gone: watchdog revert within the timeout.
    lost = [(t, s) for t, s in echoed if s["fault_heartbeat_lost"] == 1]
    assert lost, "no Status with fault_heartbeat_lost during the outage"
    assert lost[0][0] - t_down <= timeout_s + 0.3, lost[0][0] - t_down
    assert lost[0][1]["heartbeat_ok"] == 0 and abs(lost[0][1]["w_o"] - default_w_o) < 5e-4
    # No error, before, during or after, by every account of the controller.
    for link in (during, after):
        assert berr(link) == ("ERROR-ACTIVE", 0, 0), link["linkinfo"]
        xs = link["linkinfo"]["info_xstats"]
        assert (xs["bus_error"], xs["error_warning"], xs["error_passive"], xs["bus_off"]) == (0, 0, 0, 0), xs
    assert stats["rx_error_frames"] == 0 and stats["tx_dropped"] == 0 and stats["tx_errors"] == 0, stats
    assert stats["link_kind"] == "can" and (stats["can_state"], stats["berr_tx"], stats["berr_rx"]) == (0, 0, 0)
    assert stats["bus_health"] == {"tx_error_count": 0, "rx_error_count": 0, "bus_off_count": 0,
                                   "error_passive_or_warning": False, "bus_off": False}, stats["bus_health"]
    for rec in (host, robot_side):
        for _, h in rec.decoded(NODE, "BusHealth"):
            assert (h["tx_error_count"], h["rx_error_count"], h["bus_off_count"]) == (0, 0, 0), h
        for _, s in rec.decoded(NODE, "Status"):
            assert s["fault_can_error"] == 0 and s["fault_can_bus_off"] == 0, s
