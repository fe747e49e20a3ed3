# SPDX-License-Identifier: MIT
"""TOML text of generated documents for the Hypothesis tests: values of any
type written as TOML (inline tables and arrays), and character-level
mutations of the text so that the TOML parser's own errors are reached too."""

from __future__ import annotations

import json
import math
from typing import Any

from hypothesis import strategies as st


def toml_key(k: str) -> str:
    return k if k and all(c.isascii() and (c.isalnum() or c in "_-") for c in k) else json.dumps(k)


def toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        # json's escapes are TOML's, except for non-BMP surrogate pairs, which
        # ensure_ascii=False avoids
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{toml_key(k)} = {toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(type(v))


def toml_document(doc: dict[str, Any]) -> str:
    return "".join(f"{toml_key(k)} = {toml_value(v)}\n" for k, v in doc.items())


# any TOML scalar, including the ones no field accepts
scalars = st.one_of(
    st.booleans(),
    st.integers(min_value=-(2**63), max_value=2**63 - 1),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=12),
)
values = st.recursive(scalars, lambda inner: st.one_of(st.lists(inner, max_size=3),
                                                       st.dictionaries(st.text(max_size=6), inner, max_size=3)),
                      max_leaves=6)


@st.composite
def mutated(draw: st.DrawFn, text: str) -> str:
    """text, or with one slice deleted / one short string inserted."""
    kind = draw(st.sampled_from(["none", "none", "delete", "insert"]))
    if kind == "none" or not text:
        return text
    i = draw(st.integers(0, len(text) - 1))
    if kind == "delete":
        j = draw(st.integers(i, min(len(text), i + 8)))
        return text[:i] + text[j:]
    return text[:i] + draw(st.text(alphabet=st.sampled_from(list('=[]{}"\',.#\n\x00\r 0123456789e-+_abc')),
                                   min_size=1, max_size=4)) + text[i:]
