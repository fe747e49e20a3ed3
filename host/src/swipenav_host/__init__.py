# SPDX-License-Identifier: MIT
"""swipenav host tools: the light-pen gesture daemon and robotctl."""

__version__ = "0.1.0"
