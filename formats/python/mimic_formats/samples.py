"""Curated training shapes (``mimic.samples``, JSON)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import _check as C
from .errors import FormatError
from .scheme import Scheme, check_expected, scheme_from_ref, scheme_to_ref

__all__ = ["Sample", "SampleSet", "STATUSES", "read_samples", "write_samples", "samples_from_dict"]

#: Allowed sample statuses; the modeler uses the first two.
STATUSES = ("accepted", "corrected", "rejected")


@dataclass
class Sample:
    """One training shape.

    ``source`` is ``{"video": path, "frame": int}`` or ``{"image": path}``.
    ``points`` is (n, 2) float64, every point placed.
    """

    id: str
    source: dict
    person: str
    status: str
    points: np.ndarray
    note: str | None = None

    @property
    def usable(self) -> bool:
        """True for accepted and corrected samples (what the modeler trains on)."""
        return self.status in ("accepted", "corrected")


@dataclass
class SampleSet:
    """A sample file: a scheme and its samples, in file order.

    Examples
    --------
    >>> from mimic_formats import builtin_scheme
    >>> s = SampleSet(builtin_scheme("paper38"), [Sample("a#0", {"image": "a.png"}, "", "accepted", np.zeros((38, 2)))])
    >>> s.points_array(usable_only=True).shape
    (1, 38, 2)
    """

    scheme: Scheme
    samples: list = field(default_factory=list)

    def points_array(self, usable_only: bool = False) -> np.ndarray:
        """All samples' points as one (S, n, 2) array."""
        chosen = [s for s in self.samples if s.usable or not usable_only]
        return np.array([s.points for s in chosen], dtype=np.float64).reshape(len(chosen), self.scheme.n, 2)


def samples_from_dict(doc: dict, path="<samples>", scheme=None) -> SampleSet:
    """Validate a parsed ``mimic.samples`` object (see :func:`read_samples`).

    Examples
    --------
    >>> doc = {"format": "mimic.samples", "version": 1, "scheme": "paper38", "samples": []}
    >>> len(samples_from_dict(doc).samples)
    0
    """
    C.check_format_version(doc, "mimic.samples", path)
    sch = scheme_from_ref(C.need(doc, "scheme", path, ""), path)
    check_expected(sch, scheme, path)
    out, ids = [], set()
    for i, s in enumerate(C.as_list(C.need(doc, "samples", path, ""), path, "samples")):
        f = f"samples[{i}]"
        s = C.as_obj(s, path, f)
        sid = C.as_str(C.need(s, "id", path, f), path, f + ".id")
        if sid in ids:
            raise FormatError(path, f + ".id", "an id unique in the file", C.describe(sid))
        ids.add(sid)
        src = C.as_obj(C.need(s, "source", path, f), path, f + ".source")
        if "video" in src and "image" in src:
            raise FormatError(path, f + ".source", '{"video", "frame"} or {"image"}, not both', "both")
        if "video" in src:
            video = C.as_str(src["video"], path, f + ".source.video")
            frame = C.as_int(C.need(src, "frame", path, f + ".source"), path, f + ".source.frame")
            if frame < 0:
                raise FormatError(path, f + ".source.frame", "an integer >= 0", str(frame))
            source = {"video": video, "frame": frame}
        elif "image" in src:
            source = {"image": C.as_str(src["image"], path, f + ".source.image")}
        else:
            raise FormatError(path, f + ".source", '{"video", "frame"} or {"image"}', "neither")
        person = C.as_str(C.need(s, "person", path, f), path, f + ".person")
        status = C.need(s, "status", path, f)
        if status not in STATUSES:
            raise FormatError(path, f + ".status", "accepted, corrected or rejected", C.describe(status))
        pts = C.as_coords(C.need(s, "points", path, f), sch.n, path, f + ".points")
        note = s.get("note")
        if note is not None:
            note = C.as_str(note, path, f + ".note")
        out.append(Sample(sid, source, person, status, pts, note))
    return SampleSet(sch, out)


def read_samples(path, scheme=None) -> SampleSet:
    """Read a ``mimic.samples`` JSON file.

    Parameters
    ----------
    path : str or os.PathLike
    scheme : Scheme or str, optional
        Expected scheme.

    Raises
    ------
    FormatError

    Examples
    --------
    >>> import tempfile, os
    >>> from mimic_formats import builtin_scheme
    >>> p = os.path.join(tempfile.mkdtemp(), "s.json")
    >>> s = SampleSet(builtin_scheme("paper38"), [Sample("v#3", {"video": "v.webm", "frame": 3}, "me", "corrected", np.ones((38, 2)))])
    >>> write_samples(p, s)
    >>> read_samples(p).samples[0].source
    {'video': 'v.webm', 'frame': 3}
    """
    return samples_from_dict(C.load_json_object(path), path, scheme)


def _to_dict(s: SampleSet) -> dict:
    samples = []
    for x in s.samples:
        d = {
            "id": x.id,
            "source": dict(x.source),
            "person": x.person,
            "status": x.status,
            "points": C.coords_to_json(np.asarray(x.points, dtype=np.float64)),
        }
        if x.note is not None:
            d["note"] = x.note
        samples.append(d)
    return {"format": "mimic.samples", "version": 1, "scheme": scheme_to_ref(s.scheme), "samples": samples}


def write_samples(path, s: SampleSet) -> None:
    """Write a ``mimic.samples`` JSON file atomically (checked first).

    Examples
    --------
    See :func:`read_samples`.
    """
    C.write_json_checked(path, _to_dict(s), samples_from_dict)
