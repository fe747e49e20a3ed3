#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Generate the constant tables and polynomial coefficients of
firmware/core/src/fxmath.c (run once; the output is pasted into fxmath.c and
tests/c/test_fxmath.c re-derives every table entry from libm).

  rsqrt table: 192 entries, index i = (t32 >> 24) - 64 for t = t32 / 2^32 in
      [1/4, 1); entry = round(2^15 / sqrt(t_mid)), t_mid = (64 + i + 0.5) / 256.
  recip table: 128 entries, index i = (dn >> 24) - 128 for t = dn / 2^32 in
      [1/2, 1); entry = round(2^15 / t_mid), t_mid = (128 + i + 0.5) / 256.
  atan: atan(t) = t * P(t^2) on |t| <= tan(pi/8), P of degree 4, near-minimax
      (Lawson-weighted least squares on a Chebyshev grid), coefficients Q1.31.

Usage: gen_fxmath_tables.py  (prints C to stdout; no options)
"""
from __future__ import annotations

import argparse
import math

import numpy as np


def table(values: list[int], name: str) -> str:
    lines = [f"const uint16_t {name}[{len(values)}] = {{"]
    for i in range(0, len(values), 12):
        lines.append("    " + ", ".join(f"{v}u" for v in values[i:i + 12]) + ",")
    lines.append("};")
    return "\n".join(lines)


def atan_coefficients(n_coef: int = 5) -> tuple[list[int], float]:
    t_max = math.tan(math.pi / 8)
    t = np.cos(np.linspace(0, np.pi, 4001)) * 0.5 * t_max + 0.5 * t_max
    x = t * t
    a = np.stack([t * x ** j for j in range(n_coef)], 1)
    f = np.arctan(t)
    w = np.ones_like(t)
    for _ in range(300):
        sw = np.sqrt(w)
        c, *_ = np.linalg.lstsq(a * sw[:, None], f * sw, rcond=None)
        e = a @ c - f
        w = w * np.abs(e)
        w /= w.sum()
    q = [int(round(v * 2 ** 31)) for v in c]
    tt = np.linspace(0, t_max, 400001)
    xx = tt * tt
    approx = sum((q[j] / 2 ** 31) * tt * xx ** j for j in range(n_coef))
    return q, float(np.max(np.abs(approx - np.arctan(tt))))


def main() -> int:
    argparse.ArgumentParser(description=__doc__,
                            formatter_class=argparse.RawDescriptionHelpFormatter).parse_args()
    rs = [round(2 ** 15 / math.sqrt((64 + i + 0.5) / 256)) for i in range(192)]
    rc = [round(2 ** 15 / ((128 + i + 0.5) / 256)) for i in range(128)]
    print(table(rs, "fx_rsqrt_table"))
    print(table(rc, "fx_recip_table"))
    q, err = atan_coefficients()
    print(f"/* atan poly, max |error| with quantised coefficients: {err:.3e} */")
    for j, v in enumerate(q):
        print(f"#define ATAN_C{j} ((int32_t){v})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
