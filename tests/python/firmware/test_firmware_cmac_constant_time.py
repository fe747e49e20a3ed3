# SPDX-License-Identifier: MIT
"""The firmware's AES-128 / AES-CMAC (firmware/core/src/aes_cmac.c) takes no
branch and reads no memory address that depends on the key, the expected
tag or the data: valgrind's memcheck runs cmac_key_init, cmac_verify (right
and wrong tags, 1..16 bytes), cmac_compute and aes128_encrypt_block with the
secrets marked undefined (cmac_harness/ct_harness.c) and must report no
error, at -O1, -O2 (the firmware's) and -Os. The check can fail: the same
harness with a table-lookup S-box swapped in (-DCT_LEAKY_SBOX, a flag of the
harness only) or with an early-exit memcmp of the secret tag
(-DCT_LEAKY_COMPARE) is reported.

This is the x86-64 code GCC makes of the C; the Cortex-M4 image is another
compilation of the same branch-free source (its cost: make port-bench)."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]
HARNESS = Path(__file__).resolve().parent / "cmac_harness" / "ct_harness.c"
INC = ["-I", str(ROOT / "firmware" / "core" / "include"), "-I", str(ROOT / "firmware" / "core" / "src")]
CFLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-Wshadow", "-Wconversion", "-Wsign-conversion", "-g"]
MEMCHECK_EXIT = 99


def _tool(name: str, package: str) -> str:
    path = shutil.which(name)
    assert path, f"{name} not found: install {package} (tools/debian-packages.txt, make setup)"
    return path


def _memcheck(tmp_path: Path, opt: str, defines: list[str]) -> subprocess.CompletedProcess[str]:
    exe = tmp_path / ("ct" + opt + "".join(defines).replace("-D", "_"))
    build = subprocess.run([_tool("cc", "build-essential"), *CFLAGS, opt, *defines, *INC, str(HARNESS), "-o",
                            str(exe)], capture_output=True, text=True)
    assert build.returncode == 0, build.stderr
    assert (Path("/usr/include/valgrind/memcheck.h")).is_file(), "valgrind/memcheck.h missing: install valgrind"
    return subprocess.run([_tool("valgrind", "valgrind"), "--tool=memcheck", "-q",
                           f"--error-exitcode={MEMCHECK_EXIT}", "--track-origins=no", str(exe)],
                          capture_output=True, text=True, timeout=120)


def _errors(stderr: str) -> list[str]:
    return re.findall(r"==\d+== (Conditional jump or move depends on uninitialised value|"
                      r"Use of uninitialised value of size \d+)", stderr)


@pytest.mark.parametrize("opt", ["-O1", "-O2", "-Os"])
def test_memcheck_sees_no_branch_or_index_on_the_key_tag_or_data(tmp_path: Path, opt: str) -> None:
    res = _memcheck(tmp_path, opt, [])
    assert res.returncode == 0 and not _errors(res.stderr), f"memcheck ({opt}):\n{res.stderr[-4000:]}"
    assert "ct_harness: 0 wrong" in res.stdout, res.stdout + res.stderr


def test_memcheck_reports_a_table_lookup_sbox(tmp_path: Path) -> None:
    res = _memcheck(tmp_path, "-O2", ["-DCT_LEAKY_SBOX"])
    assert res.returncode == MEMCHECK_EXIT, res.stdout + res.stderr[-2000:]
    assert any(e.startswith("Use of uninitialised value") for e in _errors(res.stderr)), res.stderr[-2000:]
    assert "leaky_sub_bytes" in res.stderr
    assert "ct_harness: 0 wrong" in res.stdout  # the leaky S-box still computes AES


def test_memcheck_reports_an_early_exit_compare_of_the_secret_tag(tmp_path: Path) -> None:
    res = _memcheck(tmp_path, "-O2", ["-DCT_LEAKY_COMPARE"])
    assert res.returncode == MEMCHECK_EXIT, res.stdout + res.stderr[-2000:]
    assert any(e.startswith("Conditional jump") for e in _errors(res.stderr)), res.stderr[-2000:]
