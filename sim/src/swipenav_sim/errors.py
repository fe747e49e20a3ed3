# SPDX-License-Identifier: MIT
"""Exceptions of swipenav_sim that the command-line tools turn into a one-line
message and exit status 2 (bad input) instead of a traceback."""

from __future__ import annotations


class SimInputError(ValueError):
    """Bad user input: a scenario file, a parameter file, a trace, an option."""


class ScenarioError(SimInputError):
    """A scenario file that does not validate. str() is 'FILE: key: problem'."""

    def __init__(self, source: str, key: str, problem: str) -> None:
        self.source = source
        self.key = key
        self.problem = problem
        super().__init__(f"{source}: {key}: {problem}")


class SilError(RuntimeError):
    """The SIL binary is missing or failed."""
