"""NPZ files carry ``scheme`` (name) and ``scheme_json`` (the whole scheme)."""

from __future__ import annotations

import json

import numpy as np

from . import _check as C
from .errors import FormatError
from .scheme import Scheme, check_expected, scheme_from_dict


def read_npz_scheme(arrs: dict, path, expected) -> Scheme:
    name = C.npz_str(arrs, "scheme", path)
    text = C.npz_str(arrs, "scheme_json", path)
    doc = C.parse_json_bytes(text.encode("utf-8"), path)
    try:
        sch = scheme_from_dict(doc, path, "scheme_json")
    except FormatError as exc:
        if exc.field == C.FILE:
            raise FormatError(path, "scheme_json", exc.expected, exc.found) from None
        raise
    if sch.name != name:
        raise FormatError(path, "scheme", f'the name in scheme_json ("{sch.name}")', C.describe(name))
    check_expected(sch, expected, path)
    return sch


def npz_scheme_arrays(sch: Scheme) -> dict:
    # Compact JSON: the text is for machines, and keeps small files small.
    text = json.dumps(sch.to_dict(), separators=(",", ":"), ensure_ascii=False)
    return {"scheme": C.u0(sch.name), "scheme_json": C.u0(text)}


def npz_header(fmt: str, sch: Scheme) -> dict:
    """The arrays every scheme-carrying NPZ starts with: format, version and the scheme."""
    return {"format": C.u0(fmt), "version": np.array(1, dtype=np.int64), **npz_scheme_arrays(sch)}
