"""Kinds of file by name, inference from a file's name and content, and generic read/write."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from . import _check as C
from .errors import FormatError

__all__ = ["KINDS", "infer_kind", "read_any", "write_any", "summary"]

#: Every kind the CLI knows, in the order of SPEC.md.
KINDS = (
    "scheme",
    "points",
    "pts",
    "ljson",
    "enrollment",
    "samples",
    "model",
    "landmark_map",
    "character",
    "track",
    "packet",
    "ref68",
)

_JSON_FORMATS = {
    "mimic.scheme": "scheme",
    "mimic.points": "points",
    "mimic.samples": "samples",
    "mimic.character": "character",
}
_NPZ_FORMATS = {
    "mimic.enrollment": "enrollment",
    "mimic.expression_model": "model",
    "mimic.landmark_map": "landmark_map",
}


def infer_kind(path) -> str:
    """The kind of a file, from its extension and, for .json/.npz/.csv, its format name.

    Raises
    ------
    FormatError
        The kind cannot be told (field ``format``).

    Examples
    --------
    >>> from mimic_formats import SCHEMES_DIR
    >>> infer_kind(SCHEMES_DIR / "paper38.json")
    'scheme'
    """
    p = Path(path)
    ext = p.suffix.lower()
    if ext == ".pts":
        return "pts"
    if ext == ".ljson":
        return "ljson"
    if ext == ".bin":
        return "packet"
    if ext == ".json":
        doc = C.load_json_object(path)
        fmt = doc.get("format")
        if isinstance(fmt, str) and fmt in _JSON_FORMATS:
            return _JSON_FORMATS[fmt]
        raise FormatError(
            path, "format", "one of " + ", ".join(_JSON_FORMATS), C.describe(fmt) if "format" in doc else "missing"
        )
    if ext == ".npz":
        arrs = C.load_npz(path)
        f = arrs.get("format")
        name = str(f[()]) if f is not None and f.dtype.kind == "U" and f.shape == () else None
        if name in _NPZ_FORMATS:
            return _NPZ_FORMATS[name]
        raise FormatError(
            path, "format", "one of " + ", ".join(_NPZ_FORMATS), C.describe(name) if f is not None else "missing"
        )
    if ext == ".csv":
        first = C.read_bytes(path).split(b"\n", 1)[0].lstrip(b"\xef\xbb\xbf")
        if first.startswith(b"# format=mimic.track"):
            return "track"
        if first.startswith(b"frame,found"):
            return "ref68"
        raise FormatError(
            path,
            "format",
            "a first line '# format=mimic.track ...' or 'frame,found,...'",
            C.describe(first[:30].decode("utf-8", "replace")),
        )
    raise FormatError(
        path, C.FILE, "an extension .json, .npz, .csv, .pts, .ljson or .bin (or --kind)", C.describe(ext or "none")
    )


def _readers():
    from . import character, enrollment, expression_model, landmark_map, packet, points, ref68, samples, scheme, track

    return {
        "scheme": lambda p, s: scheme.read_scheme(p),
        "points": points.read_points,
        "pts": points.read_pts,
        "ljson": points.read_ljson,
        "enrollment": enrollment.read_enrollment,
        "samples": samples.read_samples,
        "model": expression_model.read_expression_model,
        "landmark_map": landmark_map.read_landmark_map,
        "character": character.read_character,
        "track": track.read_track,
        "packet": lambda p, s: packet.read_packet(p),
        "ref68": lambda p, s: ref68.read_ref68(p),
    }


def _writers():
    from . import character, enrollment, expression_model, landmark_map, packet, points, ref68, samples, scheme, track

    return {
        "scheme": scheme.write_scheme,
        "points": points.write_points,
        "pts": points.write_pts,
        "ljson": points.write_ljson,
        "enrollment": enrollment.write_enrollment,
        "samples": samples.write_samples,
        "model": expression_model.write_expression_model,
        "landmark_map": landmark_map.write_landmark_map,
        "character": character.write_character,
        "track": track.write_track,
        "packet": packet.write_packet,
        "ref68": ref68.write_ref68,
    }


def read_any(path, kind: str | None = None, scheme=None):
    """Read a file of any kind (inferred when ``kind`` is None); returns ``(kind, object)``.

    Examples
    --------
    >>> from mimic_formats import SCHEMES_DIR
    >>> read_any(SCHEMES_DIR / "ibug68.json")[1].n
    68
    """
    if kind is None:
        kind = infer_kind(path)
    if kind not in KINDS:
        raise FormatError(path, "kind", "one of " + ", ".join(KINDS), C.describe(kind))
    return kind, _readers()[kind](path, scheme)


def write_any(path, kind: str, obj) -> None:
    """Write ``obj`` as ``kind`` (points, pts and ljson all take a :class:`Points`).

    Examples
    --------
    >>> import tempfile, os
    >>> from mimic_formats import builtin_scheme
    >>> write_any(os.path.join(tempfile.mkdtemp(), "s.json"), "scheme", builtin_scheme("paper38"))
    """
    if kind not in KINDS:
        raise FormatError(path, "kind", "one of " + ", ".join(KINDS), C.describe(kind))
    _writers()[kind](path, obj)


def output_kind(in_kind: str, out_path) -> str:
    """What ``convert`` writes: shapes follow the output's extension, all else keeps its kind."""
    ext = Path(out_path).suffix.lower()
    if in_kind in ("points", "pts", "ljson"):
        return {".pts": "pts", ".ljson": "ljson"}.get(ext, "points")
    return in_kind


def summary(path, kind: str, obj) -> str:
    """One line describing a file, for ``check``."""
    p = C.pname(path)
    if kind == "scheme":
        return f"{p}: scheme {obj.name}, {obj.n} points, {len(obj.groups)} groups, {len(obj.lines)} lines, {len(obj.mirror)} mirror pairs"
    if kind in ("points", "pts", "ljson"):
        missing = int((~obj.placed).sum())
        return f"{p}: {kind}, scheme {obj.scheme.name}, {obj.scheme.n} points ({missing} not placed)"
    if kind == "enrollment":
        return f"{p}: enrollment, scheme {obj.scheme.name}, {obj.views} views of {obj.scheme.n} points"
    if kind == "samples":
        usable = sum(s.usable for s in obj.samples)
        return f"{p}: samples, scheme {obj.scheme.name}, {len(obj.samples)} samples ({usable} usable)"
    if kind == "model":
        return (
            f"{p}: expression model, scheme {obj.scheme.name}, m={obj.m}, n={obj.scheme.n}, "
            f"{obj.sample_count} samples, variance explained {obj.variance_explained:.3f}"
        )
    if kind == "landmark_map":
        return (
            f"{p}: landmark map, scheme {obj.scheme.name}, {obj.scheme.n} points from {obj.source} (K = {obj.k}), "
            f"{obj.sample_count} training faces"
        )
    if kind == "character":
        return (
            f"{p}: character {obj.name!r}, {obj.dims}D, {len(obj.landmarks)} landmarks, m={obj.model.m}, "
            f"{len(obj.strokes)} strokes, imitation {'yes' if obj.imitation is not None else 'no'}"
        )
    if kind == "track":
        return (
            f"{p}: track, scheme {obj.scheme}, n={obj.n}, m={obj.m}, {len(obj)} frames "
            f"({int(np.sum(obj.success))} tracked)"
        )
    if kind == "packet":
        return (
            f"{p}: packet #{obj.sequence}, n={obj.n}, m={obj.m}, t={obj.timestamp:g}s, "
            f"success={int(obj.success)}, pose={int(obj.pose_valid)}"
        )
    if kind == "ref68":
        return f"{p}: ref68, {len(obj)} frames ({int(np.sum(obj.found))} found)"
    return f"{p}: {kind}"
