# SPDX-License-Identifier: MIT
"""End-to-end tests over a real SocketCAN bus (vcan0).

They need a kernel with SocketCAN and a vcan0 that is up. `make test-vcan`
runs this directory through tools/vcan-vm/with-vcan: directly on a host that
has vcan, else inside the throwaway VM of tools/vcan-vm/run (one boot for the
whole module). There SWIPENAV_REQUIRE_VCAN=1 is set and a missing vcan0 is an
error, never a skip. A plain `pytest tests/python` on a machine without vcan
(this CI machine's kernel has no CAN) skips them with the reason.

Everything here talks to the bus through python-can and encodes/decodes through
swipenav_host.protocol (the project's DBC). The robots are the real-time SIL
binary $(BUILD)/sim/swipenav-sil-can (the firmware core on the simulated plant).

Times: inside the VM the guest's clock is QEMU's instruction counter (see
tools/vcan-vm/run --help); every timeout here is in the clock the SIL paces
itself by, and generous, since only the VM's outer --timeout is wall time.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Callable, Iterator, Mapping, Sequence

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

from e2e_support import HERE, IFACE, SIL_CAN, SIL_LOCKSTEP, Recorder, SilFactory, vcan_problem  # noqa: E402


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    mine = [it for it in items if HERE in Path(str(it.fspath)).resolve().parents]
    if not mine:
        return
    problem = vcan_problem(IFACE)
    if problem is None:
        missing = [str(p) for p in (SIL_CAN, SIL_LOCKSTEP) if not p.exists()]
        if missing:
            problem = f"missing {', '.join(missing)} (build them: make sil-can sil-build)"
    if problem is None:
        return
    required = os.environ.get("SWIPENAV_REQUIRE_VCAN") == "1" or bool(os.environ.get("SWIPENAV_E2E_INSIDE"))
    if required:
        raise pytest.UsageError(f"e2e: SWIPENAV_REQUIRE_VCAN=1 (inside the vcan runner) but {problem}")
    skip = pytest.mark.skip(reason=f"needs SocketCAN with {IFACE} up and the SIL built ({problem}); "
                                   "`make test-vcan` runs these through tools/vcan-vm/with-vcan")
    for it in mine:
        it.add_marker(skip)

@pytest.fixture
def sils(tmp_path: Path) -> Iterator[SilFactory]:
    f = SilFactory(tmp_path)
    yield f
    f.cleanup()


@pytest.fixture
def recorder_factory() -> Iterator[Callable[..., Recorder]]:
    made: list[Recorder] = []

    def make(filters: Sequence[Mapping[str, int]] | None = None, receive_own: bool = False) -> Recorder:
        r = Recorder(IFACE, filters, receive_own)
        made.append(r)
        return r

    yield make
    for r in made:
        r.close()


