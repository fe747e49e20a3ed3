# SPDX-License-Identifier: MIT
"""swipenav simulation tools."""
