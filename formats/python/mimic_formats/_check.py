"""Private helpers shared by the readers: loading containers and checking fields.

Every helper raises :class:`FormatError` and nothing else for bad input, so that
the readers built from them keep the promise of SPEC.md ("neither panics nor lets
a lower-level exception escape").
"""

from __future__ import annotations

import copy
import io
import json
import math
import os
import re
import zipfile
from typing import Any

import numpy as np

from .atomic import atomic_write_bytes, atomic_write_text
from .errors import FormatError

# Field name used for problems with the container itself (not JSON, not a zip,
# unreadable, empty): there is no spec field to name.
FILE = "(file)"


def pname(path) -> str:
    return os.fspath(path) if isinstance(path, os.PathLike) else str(path)


def describe(value: Any, limit: int = 40) -> str:
    """Short, human-readable rendering of a found value for an error message."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        s = json.dumps(value, ensure_ascii=False)
    elif isinstance(value, (int, float)):
        s = repr(value)
    elif isinstance(value, (dict, list)):
        try:
            s = json.dumps(value, ensure_ascii=False)
        except (TypeError, ValueError, RecursionError):
            s = "object" if isinstance(value, dict) else f"a list of {len(value)}"
    else:
        s = repr(value)
    return s if len(s) <= limit else s[: limit - 1] + "…"


def sub(field: str, key) -> str:
    """Join a field path: sub('samples', 3) -> 'samples[3]', sub('a', 'b') -> 'a.b'."""
    if isinstance(key, int):
        return f"{field}[{key}]"
    return f"{field}.{key}" if field else str(key)


# ---------------------------------------------------------------- containers


def read_bytes(path) -> bytes:
    try:
        with open(path, "rb") as f:
            return f.read()
    except OSError as exc:
        raise FormatError(path, FILE, "a readable file", exc.strerror or type(exc).__name__) from None


def parse_json_bytes(data: bytes, path) -> Any:
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise FormatError(path, FILE, "UTF-8 JSON", f"invalid UTF-8 at byte {exc.start}") from None
    try:
        # NaN / Infinity tokens (not JSON, but written by many tools) are parsed
        # so that the field check can reject them by name, as the Rust reader does.
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise FormatError(path, FILE, "valid JSON", f"{exc.msg} at line {exc.lineno} column {exc.colno}") from None
    except (ValueError, RecursionError) as exc:
        raise FormatError(path, FILE, "valid JSON", str(exc)[:60] or type(exc).__name__) from None


def read_text(path) -> str:
    data = read_bytes(path)
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise FormatError(path, FILE, "UTF-8 text", f"invalid UTF-8 at byte {exc.start}") from None


def load_json_object(path) -> dict:
    doc = parse_json_bytes(read_bytes(path), path)
    if not isinstance(doc, dict):
        raise FormatError(path, FILE, "a JSON object", describe(doc))
    return doc


def load_npz(path) -> dict[str, np.ndarray]:
    """Load every array of an NPZ eagerly, without pickle; wrap every failure."""
    data = read_bytes(path)
    if not data:
        raise FormatError(path, FILE, "an NPZ archive", "an empty file")
    try:
        loaded = np.load(io.BytesIO(data), allow_pickle=False)
    except Exception as exc:  # BadZipFile, ValueError (pickle), OSError, EOFError...
        raise FormatError(path, FILE, "an NPZ archive", _exc_text(exc)) from None
    if not isinstance(loaded, np.lib.npyio.NpzFile):
        raise FormatError(path, FILE, "an NPZ archive", "a single .npy array")
    out: dict[str, np.ndarray] = {}
    with loaded:
        for key in loaded.files:
            try:
                out[key] = loaded[key]
            except Exception as exc:  # corrupt member, object arrays, bad header
                raise FormatError(path, key, "a readable numpy array", _exc_text(exc)) from None
    return out


def _exc_text(exc: BaseException) -> str:
    s = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    return s if len(s) <= 80 else s[:79] + "…"


# ---------------------------------------------------------------- JSON fields


def need(obj: dict, key: str, path, field: str):
    if not isinstance(obj, dict):
        raise FormatError(path, field or FILE, "an object", describe(obj))
    if key not in obj:
        raise FormatError(path, sub(field, key), "present", "missing")
    return obj[key]


def _of_type(v, t: type, want: str, path, field: str):
    if not isinstance(v, t):
        raise FormatError(path, field, want, describe(v))
    return v


def as_str(v, path, field: str) -> str:
    return _of_type(v, str, "a string", path, field)


def as_int(v, path, field: str) -> int:
    # bool is an int in Python, not in JSON; 1.0 is a float in JSON.
    if isinstance(v, bool) or not isinstance(v, int):
        raise FormatError(path, field, "an integer", describe(v))
    return v


def as_bool(v, path, field: str) -> bool:
    return _of_type(v, bool, "true or false", path, field)


def as_num(v, path, field: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise FormatError(path, field, "a number", describe(v))
    f = float(v) if not isinstance(v, int) or abs(v) < 2**1023 else math.inf
    if not math.isfinite(f):
        raise FormatError(path, field, "a finite number", describe(v))
    return f


def as_list(v, path, field: str) -> list:
    return _of_type(v, list, "a list", path, field)


def as_obj(v, path, field: str) -> dict:
    return _of_type(v, dict, "an object", path, field)


def check_format_version(doc: dict, fmt: str, path) -> None:
    f = need(doc, "format", path, "")
    if f != fmt:
        raise FormatError(path, "format", f'"{fmt}"', describe(f))
    v = need(doc, "version", path, "")
    if isinstance(v, bool) or not isinstance(v, int) or v != 1:
        raise FormatError(path, "version", "1", describe(v))


def as_coords(v, n: int | None, path, field: str, dims: int = 2, allow_null: bool = False) -> np.ndarray:
    """A list of n ``[x, y]`` (or ``[x, y, z]``) as float64 (n, dims); nulls -> NaN rows."""
    lst = as_list(v, path, field)
    if n is not None and len(lst) != n:
        raise FormatError(path, field, f"{n} points", f"{len(lst)}")
    out = np.empty((len(lst), dims), dtype=np.float64)
    for i, p in enumerate(lst):
        f = sub(field, i)
        if not isinstance(p, list) or len(p) != dims:
            raise FormatError(path, f, f"[{', '.join('xyz'[:dims])}]", describe(p))
        if allow_null and all(c is None for c in p):
            out[i] = np.nan
            continue
        for j, c in enumerate(p):
            if c is None:
                want = "numbers, or all null for a point not placed" if allow_null else "a number"
                raise FormatError(path, f, want, describe(p))
            out[i, j] = as_num(c, path, f)
    return out


def coords_to_json(a: np.ndarray) -> list:
    """(n, d) float array -> JSON lists; all-NaN rows become nulls."""
    out = []
    for row in np.asarray(a, dtype=np.float64):
        if np.all(np.isnan(row)):
            out.append([None] * len(row))
        else:
            out.append([pyfloat(x) for x in row])
    return out


def pyfloat(x) -> float | int:
    """A float for JSON; integral values stay floats (json writes 135.0)."""
    return float(x)


def dump_json(doc) -> str:
    # allow_nan=False: a writer must never emit NaN (it would be rejected on read).
    return json.dumps(doc, indent=1, ensure_ascii=False, allow_nan=False) + "\n"


def write_json_checked(path, doc: dict, check) -> None:
    """Write ``doc`` atomically once ``check(doc, path)`` (the reader's own check) accepts it."""
    # A copy: a check may normalise what it reads, and the file must hold doc as built.
    check(copy.deepcopy(doc), path)
    atomic_write_text(path, dump_json(doc))


# ---------------------------------------------------------------- NPZ fields


def npz_need(arrs: dict, key: str, path) -> np.ndarray:
    if key not in arrs:
        raise FormatError(path, key, "present", "missing")
    return arrs[key]


def npz_str(arrs: dict, key: str, path) -> str:
    a = npz_need(arrs, key, path)
    if a.dtype.kind != "U" or a.shape != ():
        raise FormatError(path, key, "a 0-d unicode string (<U)", f"{a.dtype.str} {a.shape}")
    return str(a[()])


def npz_int(arrs: dict, key: str, path) -> int:
    a = npz_need(arrs, key, path)
    if a.dtype.kind not in "iu" or a.shape != ():
        raise FormatError(path, key, "a 0-d int64", f"{a.dtype.str} {a.shape}")
    return int(a[()])


def npz_float(arrs: dict, key: str, path) -> float:
    a = npz_array(arrs, key, path, "f8", ())
    v = float(a[()])
    return v


def npz_array(arrs: dict, key: str, path, dtype: str, shape: tuple, finite: bool = True) -> np.ndarray:
    """Check dtype (``f8``, ``f4``, ``c8``, ``i8``, ``U``) and shape (None = any length)."""
    a = npz_need(arrs, key, path)
    want = np.dtype(dtype) if dtype != "U" else None
    if want is None:
        ok = a.dtype.kind == "U"
    elif want.kind == "i":
        ok = a.dtype.kind in "iu"  # any integer width reads; writers use int64
    else:
        ok = a.dtype.kind == want.kind and a.dtype.itemsize == want.itemsize
    if not ok:
        wname = {"f8": "float64", "f4": "float32", "c8": "complex64", "i8": "int64", "U": "unicode (<U)"}[dtype]
        raise FormatError(path, key, f"dtype {wname}", a.dtype.str)
    if len(a.shape) != len(shape) or any(w is not None and w != s for w, s in zip(shape, a.shape)):
        wshape = "(" + ", ".join("*" if w is None else str(w) for w in shape) + ("," if len(shape) == 1 else "") + ")"
        raise FormatError(path, key, f"shape {wshape}", str(tuple(a.shape)))
    if finite and a.dtype.kind in "fc" and not np.all(np.isfinite(a)):
        bad = np.argwhere(~np.isfinite(a))[0]
        raise FormatError(path, key + "".join(f"[{int(i)}]" for i in bad), "finite numbers", "NaN or infinity")
    if want is not None and want.kind in "iu":
        a = a.astype(np.int64)
    elif want is not None:
        a = a.astype(want.newbyteorder("="))
    return a


def npz_check_format_version(arrs: dict, fmt: str, path) -> None:
    f = npz_need(arrs, "format", path)
    if f.dtype.kind != "U" or f.shape != () or str(f[()]) != fmt:
        found = describe(str(f[()])) if f.dtype.kind == "U" and f.shape == () else f"{f.dtype.str} {f.shape}"
        raise FormatError(path, "format", f'"{fmt}"', found)
    v = npz_need(arrs, "version", path)
    if v.dtype.kind not in "iu" or v.shape != () or int(v[()]) != 1:
        found = str(v[()]) if v.shape == () else f"{v.dtype.str} {v.shape}"
        raise FormatError(path, "version", "1 (int64, 0-d)", found)


def npz_bytes(arrays: dict[str, np.ndarray], allow_pickle: bool = False) -> bytes:
    """An uncompressed NPZ like ``np.savez`` writes, but byte-for-byte reproducible.

    ``np.savez`` stamps each member with the current time; a fixed time makes
    the same arrays give the same file (test vectors do not churn in git).
    """
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_STORED) as zf:
        for key, arr in arrays.items():
            member = io.BytesIO()
            np.lib.format.write_array(member, np.asanyarray(arr), allow_pickle=allow_pickle)
            info = zipfile.ZipInfo(f"{key}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_STORED
            info.external_attr = 0o644 << 16
            zf.writestr(info, member.getvalue())
    return buf.getvalue()


def npz_feature_layout(arrs: dict, path, keys: tuple[str, str, str]) -> tuple[int, int, int]:
    """A gradient-histogram layout (patch, cell, bins) under ``keys``: sizes in
    1..4096, the cell dividing 2·patch. Returns the three sizes."""
    sizes = []
    for key in keys:
        v = npz_int(arrs, key, path)
        if not 1 <= v <= 4096:
            raise FormatError(path, key, "a size in 1..=4096", str(v))
        sizes.append(v)
    patch, cell, bins = sizes
    if (2 * patch) % cell:
        raise FormatError(path, keys[1], f"a divisor of 2·{keys[0]} = {2 * patch}", str(cell))
    return patch, cell, bins


def write_npz_checked(path, arrays: dict[str, np.ndarray], check) -> None:
    """Write ``arrays`` atomically once ``check(arrays, path)`` (the reader's own check) accepts them."""
    check(arrays, path)
    atomic_write_bytes(path, npz_bytes(arrays))


def npz_opt_strings(arrs: dict, key: str, path, n: int) -> list[str] | None:
    """An optional (n,) unicode array as a list, None where the file has no ``key``."""
    if key not in arrs:
        return None
    return [str(s) for s in npz_array(arrs, key, path, "U", (n,))]


def npz_sample_arrays(count: int, ids) -> dict[str, np.ndarray]:
    """``sample_count``, and ``sample_ids`` where the ids are known."""
    arrs = {"sample_count": np.array(int(count), dtype=np.int64)}
    if ids is not None:
        arrs["sample_ids"] = u1(ids)
    return arrs


def u1(strings) -> np.ndarray:
    """A (len,) numpy unicode array, the spec's NPZ list of strings (also when empty)."""
    return np.array([str(s) for s in strings], dtype=np.str_).reshape(len(strings))


def u0(s: str) -> np.ndarray:
    """A 0-d numpy unicode array, the spec's NPZ string."""
    return np.array(str(s), dtype=np.str_)


# ---------------------------------------------------------------- text numbers


def fmt_float(x: float) -> str:
    """Shortest text that reads back to the same float64 (repr); integers without '.0'."""
    x = float(x)
    if x.is_integer() and abs(x) < 1e15:
        return str(int(x)) if x != 0 else "0"
    return repr(x)


_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")


def parse_float_cell(s: str, path, field: str) -> float:
    # Python's float() also takes "1_000", " 1", "nan" and "inf": a plain decimal
    # number is what every other reader (Rust, pandas) agrees on.
    if not _NUMBER.fullmatch(s):
        raise FormatError(path, field, "a number", describe(s))
    v = float(s)
    if not math.isfinite(v):
        raise FormatError(path, field, "a finite number", describe(s))
    return v


def parse_int_cell(s: str, path, field: str) -> int:
    t = s.strip()
    if not t or not (t.isdigit() or (t[0] in "+-" and t[1:].isdigit())):
        raise FormatError(path, field, "an integer", describe(s))
    return int(t)
