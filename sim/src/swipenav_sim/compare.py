# SPDX-License-Identifier: MIT
"""Comparing two runs of the same scenario (SIL vs reference model)."""

from __future__ import annotations

from dataclasses import asdict, dataclass

from .metrics import max_path_deviation, path_length
from .trace import Trace


@dataclass(frozen=True)
class Comparison:
    max_deviation_m: float      # max distance from a path point of a to the polyline of b
    max_deviation_back_m: float  # the same from b to a (a symmetric check: Hausdorff = max of both)
    path_length_a_m: float
    path_length_b_m: float
    path_length_rel_diff: float  # |L_a - L_b| / L_b

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


def compare_traces(a: Trace, b: Trace) -> Comparison:
    la = path_length(a.col("x_true_m"), a.col("y_true_m"))
    lb = path_length(b.col("x_true_m"), b.col("y_true_m"))
    rel = abs(la - lb) / lb if lb > 0 else (0.0 if la == 0 else float("inf"))
    return Comparison(max_path_deviation(a, b), max_path_deviation(b, a), la, lb, rel)
