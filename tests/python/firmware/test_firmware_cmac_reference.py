# SPDX-License-Identifier: MIT
"""The firmware's AES-128 and AES-CMAC (firmware/core/src/aes_cmac.c, built
here with cc and the core's warning set into a small program) agree with the
`cryptography` package, the host's signer, on 2,000 random keys and messages
of every length 0..64 (each length about 30 times): the full CMAC tag, one
AES block, a truncated reference tag (1..16 bytes) accepted and the same tag
with one random bit flipped refused."""

from __future__ import annotations

import random
import shutil
import subprocess
from pathlib import Path

import pytest
from cryptography.hazmat.primitives.ciphers import Cipher, algorithms, modes
from cryptography.hazmat.primitives.cmac import CMAC

ROOT = Path(__file__).resolve().parents[3]
SRC = ROOT / "firmware" / "core" / "src" / "aes_cmac.c"
INC = ROOT / "firmware" / "core" / "include"
CLI = Path(__file__).resolve().parent / "cmac_harness" / "ref_cli.c"
CWARN = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-Wpedantic", "-Wshadow", "-Wconversion",
         "-Wsign-conversion", "-Wstrict-prototypes", "-Wmissing-prototypes", "-Wdouble-promotion", "-Wundef",
         "-Wcast-align"]
CASES = 2000


@pytest.fixture(scope="module")
def ref_cli(tmp_path_factory: pytest.TempPathFactory) -> Path:
    cc = shutil.which("cc")
    assert cc, "no C compiler (cc): install build-essential (make setup)"
    out = tmp_path_factory.mktemp("cmac") / "ref_cli"
    obj = out.with_suffix(".o")
    for cmd in ([cc, *CWARN, "-O2", "-I", str(INC), "-c", str(SRC), "-o", str(obj)],
                [cc, "-std=c99", "-O2", "-I", str(INC), str(CLI), str(obj), "-o", str(out)]):
        res = subprocess.run(cmd, capture_output=True, text=True)
        assert res.returncode == 0, f"{' '.join(cmd)}:\n{res.stderr}"
    return out


def _cmac(key: bytes, msg: bytes) -> bytes:
    c = CMAC(algorithms.AES(key))
    c.update(msg)
    return c.finalize()


def _aes(key: bytes, block: bytes) -> bytes:
    enc = Cipher(algorithms.AES(key), modes.ECB()).encryptor()
    return enc.update(block) + enc.finalize()


def test_firmware_cmac_matches_cryptography_on_2000_random_keys_and_messages(ref_cli: Path) -> None:
    rng = random.Random(4493)
    cases = []
    for i in range(CASES):
        key = rng.randbytes(16)
        msg = rng.randbytes(i % 65)
        n = rng.randint(1, 16)
        cases.append((key, rng.randbytes(16), msg, n, rng.randrange(8 * n)))
    lines = [f"{k.hex()} {b.hex()} {m.hex() or '-'} {_cmac(k, m).hex()} {n} {bit}\n" for k, b, m, n, bit in cases]
    res = subprocess.run([str(ref_cli)], input="".join(lines), capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr
    out = res.stdout.splitlines()
    assert len(out) == CASES
    for (key, block, msg, n, bit), line in zip(cases, out):
        tag, enc, ok, flipped = line.split()
        where = f"key {key.hex()} msg {msg.hex() or '(empty)'}"
        assert tag == _cmac(key, msg).hex(), where
        assert enc == _aes(key, block).hex(), f"AES of {block.hex()} under {key.hex()}"
        assert (ok, flipped) == ("1", "0"), f"{where}: verify of the {n}-byte tag, bit {bit} flipped"


def test_firmware_cmac_differs_from_cryptography_under_another_key(ref_cli: Path) -> None:
    """The comparison can fail: a tag computed under a key one bit away is
    not the firmware's tag, and the firmware refuses it."""
    key = bytes(range(16))
    other = bytes([key[0] ^ 1]) + key[1:]
    msg = b"\x00\x05\x02\x01\x01\x00\x00\x00\x2a"
    wrong = _cmac(other, msg)
    res = subprocess.run([str(ref_cli)], input=f"{key.hex()} {bytes(16).hex()} {msg.hex()} {wrong.hex()} 4 0\n",
                         capture_output=True, text=True, timeout=10)
    assert res.returncode == 0, res.stderr
    tag, _, ok, _ = res.stdout.split()
    assert tag == _cmac(key, msg).hex() != wrong.hex()
    assert ok == "0"
