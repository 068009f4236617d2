"""The one exception every mimic_formats reader raises for bad input."""

from __future__ import annotations

import os

__all__ = ["FormatError"]


class FormatError(ValueError):
    """A file (or in-memory object) does not follow SPEC.md.

    Parameters
    ----------
    path : str or os.PathLike
        The file the problem is in (or a description such as ``"<packet>"``).
    field : str
        Field path, with dots and brackets: ``samples[3].points[12]``.
    expected : str
        What the spec asks for.
    found : str
        What is there instead.

    Attributes
    ----------
    path, field, expected, found : str
        As given; ``str(err)`` is
        ``"{path}: field '{field}': expected {expected}, found {found}"``.

    Examples
    --------
    >>> err = FormatError("model.npz", "eigenvalues", "shape (10,)", "(9,)")
    >>> str(err)
    "model.npz: field 'eigenvalues': expected shape (10,), found (9,)"
    >>> isinstance(err, ValueError)
    True
    """

    def __init__(self, path, field: str, expected: str, found: str):
        self.path = os.fspath(path) if isinstance(path, os.PathLike) else str(path)
        self.field = str(field)
        self.expected = str(expected)
        self.found = str(found)
        super().__init__(f"{self.path}: field '{self.field}': expected {self.expected}, found {self.found}")

    def __reduce__(self):
        # Keep the exception picklable (multiprocessing, pytest-xdist).
        return (type(self), (self.path, self.field, self.expected, self.found))
