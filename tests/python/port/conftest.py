# SPDX-License-Identifier: MIT
"""Shared fixtures of the STM32F4 port's tests: build the two images (and the
native twin of the QEMU scenario) once per session through make, so the tests
check exactly what `make firmware` / `make firmware-qemu` produce, and boot
the QEMU image once."""
from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]
TOOLS = ROOT / "firmware" / "port" / "stm32f4" / "tools"
BUILD = ROOT / "build"
FW_ELF = BUILD / "firmware" / "stm32f4" / "swipenav.elf"
FWQ_ELF = BUILD / "firmware" / "stm32f4-qemu" / "swipenav-qemu.elf"
NATIVE_SCENARIO = BUILD / "tests" / "port_stm32f4" / "scenario_native"

if str(TOOLS) not in sys.path:
    sys.path.insert(0, str(TOOLS))


def _need(tool: str) -> None:
    if shutil.which(tool) is None:
        pytest.fail(f"{tool} is not installed (tools/debian-packages.txt, make setup)")


QEMU_TIMEOUT_S = 60.0


@pytest.fixture(scope="session")
def images() -> dict[str, Path]:
    _need("arm-none-eabi-gcc")
    res = subprocess.run(["make", "-C", str(ROOT), "firmware", "firmware-qemu", "port-native-scenario"],
                         capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, f"make failed:\n{res.stdout[-3000:]}\n{res.stderr[-3000:]}"
    return {"real": FW_ELF, "qemu": FWQ_ELF, "native": NATIVE_SCENARIO}


@pytest.fixture(scope="session")
def qemu_run(images):
    """One boot of the QEMU image for the whole session (its scenario takes a few seconds)."""
    import run_qemu
    return run_qemu.run_qemu("qemu-system-arm", images["qemu"], QEMU_TIMEOUT_S)
