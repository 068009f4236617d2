"""A drawn (2D) or meshed (3D) character and its imitation model (``mimic.character``, JSON)."""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from . import _check as C
from .errors import FormatError

__all__ = [
    "ModelRef",
    "Stroke",
    "Sketch",
    "Imitation",
    "Character",
    "slot_names",
    "read_character",
    "write_character",
    "character_from_dict",
]

#: A ± sketch without an ``edited`` flag counts as edited when a coordinate
#: differs from the mean sketch's by more than this (character units): GUIs hold
#: positions in float32, so an untouched copy of the mean is off by far less,
#: while no hand edit is that small.
EDIT_TOLERANCE = 1e-3
_COLOR = re.compile(r"#[0-9a-fA-F]{6}(?:[0-9a-fA-F]{2})?")
#: Tolerance of the unit-norm check of imitation modes.
MODE_TOLERANCE = 1e-6


def slot_names(m: int) -> list[str]:
    """The 2m+1 sketch slots, in canonical order.

    Examples
    --------
    >>> slot_names(2)
    ['mean', '+1', '-1', '+2', '-2']
    """
    out = ["mean"]
    for k in range(1, m + 1):
        out += [f"+{k}", f"-{k}"]
    return out


@dataclass
class ModelRef:
    """The expression model a character was drawn against."""

    path: str
    m: int
    scheme: str
    eigenvalues: np.ndarray


@dataclass
class Stroke:
    """A smooth curve through landmark indices."""

    points: list
    closed: bool = False
    width: float = 2.0
    color: str = "#000000"
    fill: str | None = None


@dataclass
class Sketch:
    """The character at one slot: ``"mean"`` or ``"+k"`` / ``"-k"`` (e_k = ±3σ_k)."""

    slot: str
    landmarks: np.ndarray
    background: str | None = None
    #: True: a person changed this slot by hand; False: a tool filled it
    #: (``modeler prefill``); None (files from before the flag): see
    #: :meth:`Character.is_edited`. Not written when None.
    edited: bool | None = None


@dataclass
class Imitation:
    """Derived imitation model (eq. 11-12): ``mean`` (l, dims), ``modes`` (m, l, dims), ``sigma`` (m,)."""

    mean: np.ndarray
    modes: np.ndarray
    sigma: np.ndarray
    modes_negative: np.ndarray | None = None
    sigma_negative: np.ndarray | None = None


@dataclass
class Character:
    """A character file.

    Attributes
    ----------
    name : str
    dims : int
        2 (line sketch) or 3 (mesh).
    canvas : tuple of float
        ``(width, height)``.
    model : ModelRef
    landmarks : list of str
    strokes : list of Stroke
    sketches : list of Sketch
        Exactly 2m+1, file order kept; :meth:`sketch` finds one by slot.
    mesh : numpy.ndarray (F, 3) int64 or None
    imitation : Imitation or None
    correspondence : list of (str, str) or None
        Ties of character landmarks to face points (``(landmark, face_point)``,
        each landmark at most once), for ``modeler prefill``. Not written when None.

    Examples
    --------
    >>> c = Character("dot", 2, (100.0, 100.0), ModelRef("m.npz", 0, "paper38", np.zeros(0)),
    ...               ["a", "b"], [Stroke([0, 1])], [Sketch("mean", np.zeros((2, 2)))])
    >>> c.sketch("mean").landmarks.shape
    (2, 2)
    """

    name: str
    dims: int
    canvas: tuple
    model: ModelRef
    landmarks: list
    strokes: list
    sketches: list
    mesh: np.ndarray | None = None
    imitation: Imitation | None = None
    correspondence: list | None = None

    def sketch(self, slot: str) -> Sketch:
        """The sketch of ``slot`` (KeyError if absent)."""
        for s in self.sketches:
            if s.slot == slot:
                return s
        raise KeyError(slot)

    def is_edited(self, slot: str) -> bool:
        """Whether a person changed ``slot`` by hand.

        Its ``edited`` flag, or without one (files from before the flag)
        whether a ± slot differs from the mean sketch by more than
        :data:`EDIT_TOLERANCE`. The mean, always drawn and never pre-filled,
        counts only by its flag; a slot the character lacks is not edited.

        Examples
        --------
        >>> ref = ModelRef("m.npz", 1, "paper38", np.ones(1))
        >>> sk = [Sketch("mean", np.zeros((1, 2))), Sketch("+1", np.ones((1, 2))),
        ...       Sketch("-1", np.ones((1, 2)), edited=False)]
        >>> c = Character("x", 2, (9.0, 9.0), ref, ["a"], [], sk)
        >>> [c.is_edited(s) for s in ("mean", "+1", "-1", "+2")]
        [False, True, False, False]
        """
        try:
            s = self.sketch(slot)
        except KeyError:
            return False
        if s.edited is not None:
            return bool(s.edited)
        if slot == "mean":
            return False
        try:
            mean = np.asarray(self.sketch("mean").landmarks, dtype=np.float64)
        except KeyError:
            return False
        here = np.asarray(s.landmarks, dtype=np.float64)
        return here.shape != mean.shape or bool(np.any(np.abs(here - mean) > EDIT_TOLERANCE))

    def imitate(self, e) -> np.ndarray:
        """Character shape for expression ``e`` (model-frame units): ``ū + Σ (e_i/σ^V_i) σ_i ũ_i``.

        Uses the negative modes for ``e_i < 0`` when the model is asymmetric.
        The result is in the character's own frame (not yet inverse-aligned).

        Examples
        --------
        >>> imi = Imitation(np.zeros((1, 2)), np.array([[[1.0, 0.0]]]), np.array([2.0]))
        >>> c = Character("x", 2, (1.0, 1.0), ModelRef("m.npz", 1, "paper38", np.array([4.0])),
        ...               ["a"], [], [], None, imi)
        >>> c.imitate([2.0]).tolist()     # e/σ^V = 1 -> one σ along the mode
        [[2.0, 0.0]]
        """
        if self.imitation is None:
            raise ValueError("character has no imitation model")
        imi = self.imitation
        e = np.asarray(e, dtype=np.float64)
        sv = np.sqrt(np.asarray(self.model.eigenvalues, dtype=np.float64))
        u = np.array(imi.mean, dtype=np.float64)
        for i, ei in enumerate(e):
            if ei < 0 and imi.modes_negative is not None:
                mode, sig = imi.modes_negative[i], imi.sigma_negative[i]
            else:
                mode, sig = imi.modes[i], imi.sigma[i]
            u = u + (ei / sv[i]) * sig * np.asarray(mode)
        return u


def _color(v, path, f) -> str:
    if not isinstance(v, str) or not _COLOR.fullmatch(v):
        raise FormatError(path, f, '"#rrggbb" or "#rrggbbaa"', C.describe(v))
    return v


def _array(v, shape, path, f) -> np.ndarray:
    """A nested JSON list of finite numbers with exactly ``shape``."""
    if 0 in shape:
        # m = 0: numpy cannot see (0, l, dims) in [], so accept the empty list as it is.
        if v != []:
            raise FormatError(path, f, "an empty list", C.describe(v))
        return np.zeros(shape, dtype=np.float64)
    try:
        a = np.array(v, dtype=object)
    except Exception:  # ragged lists in some numpy versions
        a = None
    if a is None or a.shape != tuple(shape):
        found = "a ragged list" if a is None else f"shape {a.shape}"
        raise FormatError(path, f, f"shape {tuple(shape)}", found)
    out = np.empty(shape, dtype=np.float64)
    for idx in np.ndindex(*shape):
        out[idx] = C.as_num(a[idx], path, f + "".join(f"[{i}]" for i in idx))
    return out


def _unit_modes(modes, sigma, path, f) -> None:
    for i, mode in enumerate(modes):
        nv = float(np.linalg.norm(mode))
        # A zero spread (sigma 0) leaves the direction undefined: a zero mode is fine then.
        if abs(nv - 1.0) > MODE_TOLERANCE and not (sigma[i] == 0 and nv == 0):
            raise FormatError(path, f"{f}[{i}]", "unit norm", f"norm {nv:.9g}")


def character_from_dict(doc: dict, path="<character>") -> Character:
    """Validate a parsed ``mimic.character`` object (see :func:`read_character`).

    Examples
    --------
    >>> doc = {"format": "mimic.character", "version": 1, "name": "x", "dims": 2,
    ...        "canvas": {"width": 10, "height": 10},
    ...        "model": {"path": "m.npz", "m": 0, "scheme": "paper38", "eigenvalues": []},
    ...        "landmarks": ["a", "b"], "strokes": [],
    ...        "sketches": [{"slot": "mean", "landmarks": [[0, 0], [1, 1]], "background": None}],
    ...        "mesh": None, "imitation": None}
    >>> character_from_dict(doc).dims
    2
    """
    # The fields are read in file order and each step raises at its first
    # fault, so a file with several faults always gives the same error (the
    # shared invalid vectors pin it). Later steps need what earlier ones found:
    # m for the sketches and imitation, the landmark count l for every index.
    C.check_format_version(doc, "mimic.character", path)
    name = C.as_str(C.need(doc, "name", path, ""), path, "name")
    dims = _dims(doc, path)
    canvas = _canvas(doc, path)
    model = _model_ref(doc, path)
    m = model.m
    names = _landmark_names(doc, path)
    l = len(names)
    strokes = _strokes(doc, l, path)
    sketches = _sketches(doc, m, l, dims, path)
    mesh = _mesh(doc, l, dims, path)
    imitation = doc.get("imitation")
    if imitation is not None:
        imitation = _imitation(imitation, m, l, dims, path)
    corr = doc.get("correspondence")
    if corr is not None:
        corr = _correspondence(corr, names, path)
    return Character(name, dims, canvas, model, names, strokes, sketches, mesh, imitation, corr)


# The steps of character_from_dict, in the order it runs them.


def _dims(doc, path) -> int:
    """``dims``: 2 or 3, a JSON integer (not ``true``, not ``2.0``)."""
    dims = C.need(doc, "dims", path, "")
    if isinstance(dims, bool) or dims not in (2, 3) or not isinstance(dims, int):
        raise FormatError(path, "dims", "2 or 3", C.describe(dims))
    return dims


def _canvas(doc, path) -> tuple:
    """``canvas``: ``(width, height)``, both > 0."""
    cv = C.as_obj(C.need(doc, "canvas", path, ""), path, "canvas")
    cw = C.as_num(C.need(cv, "width", path, "canvas"), path, "canvas.width")
    ch = C.as_num(C.need(cv, "height", path, "canvas"), path, "canvas.height")
    for k, v in (("width", cw), ("height", ch)):
        if v <= 0:
            raise FormatError(path, f"canvas.{k}", "> 0", repr(v))
    return (cw, ch)


def _model_ref(doc, path) -> ModelRef:
    """``model``: the face model the character was drawn against, with its m
    eigenvalues (all > 0: :meth:`Character.imitate` divides by their roots)."""
    md = C.as_obj(C.need(doc, "model", path, ""), path, "model")
    mpath = C.as_str(C.need(md, "path", path, "model"), path, "model.path")
    m = C.as_int(C.need(md, "m", path, "model"), path, "model.m")
    if m < 0:
        raise FormatError(path, "model.m", "an integer >= 0", str(m))
    msch = C.as_str(C.need(md, "scheme", path, "model"), path, "model.scheme")
    evl = C.as_list(C.need(md, "eigenvalues", path, "model"), path, "model.eigenvalues")
    if len(evl) != m:
        raise FormatError(path, "model.eigenvalues", f"m = {m} values", str(len(evl)))
    ev = np.array([C.as_num(x, path, f"model.eigenvalues[{i}]") for i, x in enumerate(evl)], dtype=np.float64)
    for i, x in enumerate(ev):
        if x <= 0:
            raise FormatError(path, f"model.eigenvalues[{i}]", "> 0", repr(float(x)))
    return ModelRef(mpath, m, msch, ev)


def _landmark_names(doc, path) -> list:
    """``landmarks``: at least one name, each once (strokes and ties name them)."""
    lms = C.as_list(C.need(doc, "landmarks", path, ""), path, "landmarks")
    if not lms:
        raise FormatError(path, "landmarks", "at least 1 landmark", "none")
    names = []
    for i, x in enumerate(lms):
        x = C.as_str(x, path, f"landmarks[{i}]")
        if x in names:
            raise FormatError(path, f"landmarks[{i}]", "a unique name", C.describe(x))
        names.append(x)
    return names


def _landmark_index(v, l, path, f) -> int:
    """An index into the ``l`` landmarks (``l`` >= 1: _landmark_names refuses none)."""
    v = C.as_int(v, path, f)
    if not 0 <= v < l:
        raise FormatError(path, f, f"a landmark index in 0..{l - 1}", str(v))
    return v


def _strokes(doc, l, path) -> list:
    """``strokes``: curves through at least 2 landmarks, width > 0, colours ``#rrggbb[aa]``."""
    strokes = []
    for i, s in enumerate(C.as_list(C.need(doc, "strokes", path, ""), path, "strokes")):
        f = f"strokes[{i}]"
        s = C.as_obj(s, path, f)
        sp = C.as_list(C.need(s, "points", path, f), path, f + ".points")
        if len(sp) < 2:
            raise FormatError(path, f + ".points", "at least 2 landmark indices", str(len(sp)))
        sp = [_landmark_index(v, l, path, f"{f}.points[{j}]") for j, v in enumerate(sp)]
        closed = C.as_bool(C.need(s, "closed", path, f), path, f + ".closed")
        width = C.as_num(C.need(s, "width", path, f), path, f + ".width")
        if width <= 0:
            raise FormatError(path, f + ".width", "> 0", repr(width))
        color = _color(C.need(s, "color", path, f), path, f + ".color")
        fill = s.get("fill")
        if fill is not None:
            fill = _color(fill, path, f + ".fill")
        strokes.append(Stroke(sp, closed, width, color, fill))
    return strokes


def _sketches(doc, m, l, dims, path) -> list:
    """``sketches``: exactly the 2m+1 slots, each once, in any order (kept), each
    with l landmarks of ``dims`` coordinates."""
    sk = C.as_list(C.need(doc, "sketches", path, ""), path, "sketches")
    if len(sk) != 2 * m + 1:
        raise FormatError(path, "sketches", f"2m+1 = {2 * m + 1} sketches", str(len(sk)))
    wanted = set(slot_names(m))
    sketches, seen = [], set()
    for i, s in enumerate(sk):
        f = f"sketches[{i}]"
        s = C.as_obj(s, path, f)
        slot = C.need(s, "slot", path, f)
        if not isinstance(slot, str) or slot not in wanted:
            raise FormatError(
                path, f + ".slot", f"one of mean, +1, -1, ... +{m}, -{m}" if m else '"mean"', C.describe(slot)
            )
        if slot in seen:
            raise FormatError(path, f + ".slot", "each slot once", f"{slot} again")
        seen.add(slot)
        lm = C.as_coords(C.need(s, "landmarks", path, f), l, path, f + ".landmarks", dims=dims)
        bg = s.get("background")
        if bg is not None:
            bg = C.as_str(bg, path, f + ".background")
        edited = s.get("edited")
        if edited is not None:
            edited = C.as_bool(edited, path, f + ".edited")
        sketches.append(Sketch(slot, lm, bg, edited))
    return sketches


def _mesh(doc, l, dims, path) -> np.ndarray | None:
    """``mesh``: triangles of landmark indices, (F, 3) int64; required when
    dims is 3 (a 3D character is drawn as its mesh), optional otherwise."""
    mesh = doc.get("mesh")
    if mesh is None:
        if dims == 3:
            raise FormatError(path, "mesh", 'a mesh {"faces": [...]} (dims is 3)', "null")
        return None
    mesh = C.as_obj(mesh, path, "mesh")
    faces = C.as_list(C.need(mesh, "faces", path, "mesh"), path, "mesh.faces")
    arr = np.zeros((len(faces), 3), dtype=np.int64)
    for i, t in enumerate(faces):
        f = f"mesh.faces[{i}]"
        if not isinstance(t, list) or len(t) != 3:
            raise FormatError(path, f, "a triangle [i, j, k]", C.describe(t))
        arr[i] = [_landmark_index(v, l, path, f"{f}[{j}]") for j, v in enumerate(t)]
    return arr


def _imitation(imitation, m, l, dims, path) -> Imitation:
    """The ``imitation`` block (eq. 11-12): mean (l, dims), m unit modes and
    their sigmas >= 0; the asymmetric negative halves come as a pair or not at all."""
    im = C.as_obj(imitation, path, "imitation")
    mean = _array(C.need(im, "mean", path, "imitation"), (l, dims), path, "imitation.mean")
    modes = _array(C.need(im, "modes", path, "imitation"), (m, l, dims), path, "imitation.modes")
    sigma = _array(C.need(im, "sigma", path, "imitation"), (m,), path, "imitation.sigma")
    _nonnegative(sigma, path, "imitation.sigma")
    _unit_modes(modes, sigma, path, "imitation.modes")
    has_mn, has_sn = im.get("modes_negative") is not None, im.get("sigma_negative") is not None
    if has_mn != has_sn:
        missing = "imitation.sigma_negative" if has_mn else "imitation.modes_negative"
        raise FormatError(path, missing, "present (modes_negative and sigma_negative go together)", "missing")
    mn = sn = None
    if has_mn:
        mn = _array(im["modes_negative"], (m, l, dims), path, "imitation.modes_negative")
        sn = _array(im["sigma_negative"], (m,), path, "imitation.sigma_negative")
        _nonnegative(sn, path, "imitation.sigma_negative")
        _unit_modes(mn, sn, path, "imitation.modes_negative")
    return Imitation(mean, modes, sigma, mn, sn)


def _nonnegative(sigma, path, f) -> None:
    """Spreads are >= 0 (0: the character does not move for that mode)."""
    for i, x in enumerate(sigma):
        if x < 0:
            raise FormatError(path, f"{f}[{i}]", ">= 0", repr(float(x)))


def _correspondence(v, names, path) -> list:
    """``{"pairs": [[landmark, face_point], ...]}``, each landmark at most once.

    The face point is not checked here: its scheme comes with the model, which
    the user of the ties reads.
    """
    co = C.as_obj(v, path, "correspondence")
    pairs = C.as_list(C.need(co, "pairs", path, "correspondence"), path, "correspondence.pairs")
    out, seen = [], set()
    for i, p in enumerate(pairs):
        f = f"correspondence.pairs[{i}]"
        if not isinstance(p, list) or len(p) != 2:
            raise FormatError(path, f, "a pair [character_landmark, face_point]", C.describe(p))
        lm = C.as_str(p[0], path, f + "[0]")
        if lm not in names:
            raise FormatError(path, f + "[0]", "one of the character's landmarks", C.describe(lm))
        if lm in seen:
            raise FormatError(path, f + "[0]", "each landmark once", f'"{lm}" again')
        seen.add(lm)
        face = C.as_str(p[1], path, f + "[1]")
        if not face:
            raise FormatError(path, f + "[1]", "a face point name", "an empty string")
        out.append((lm, face))
    return out


def read_character(path, scheme=None) -> Character:
    """Read a ``mimic.character`` JSON file.

    Parameters
    ----------
    path : str or os.PathLike
    scheme : Scheme or str, optional
        When given, ``model.scheme`` must name it.

    Raises
    ------
    FormatError

    Examples
    --------
    >>> import tempfile, os
    >>> p = os.path.join(tempfile.mkdtemp(), "c.json")
    >>> c = Character("dot", 2, (100.0, 100.0), ModelRef("m.npz", 0, "paper38", np.zeros(0)),
    ...               ["a", "b"], [Stroke([0, 1])], [Sketch("mean", np.zeros((2, 2)))])
    >>> write_character(p, c)
    >>> read_character(p).strokes[0].points
    [0, 1]
    """
    c = character_from_dict(C.load_json_object(path), path)
    if scheme is not None:
        from .scheme import load_scheme

        want = load_scheme(scheme).name
        if c.model.scheme != want:
            raise FormatError(path, "model.scheme", f'"{want}"', C.describe(c.model.scheme))
    return c


def _lists(a) -> list:
    return np.asarray(a, dtype=np.float64).tolist()


def _to_dict(c: Character) -> dict:
    doc = {
        "format": "mimic.character",
        "version": 1,
        "name": c.name,
        "dims": int(c.dims),
        "canvas": {"width": float(c.canvas[0]), "height": float(c.canvas[1])},
        "model": {
            "path": c.model.path,
            "m": int(c.model.m),
            "scheme": c.model.scheme,
            "eigenvalues": _lists(c.model.eigenvalues),
        },
        "landmarks": list(c.landmarks),
        "strokes": [
            {
                "points": [int(i) for i in s.points],
                "closed": bool(s.closed),
                "width": float(s.width),
                "color": s.color,
                "fill": s.fill,
            }
            for s in c.strokes
        ],
        "sketches": [_sketch_dict(s) for s in c.sketches],
        "mesh": None if c.mesh is None else {"faces": np.asarray(c.mesh, dtype=np.int64).tolist()},
        "imitation": None,
    }
    if c.imitation is not None:
        im = c.imitation
        d = {"mean": _lists(im.mean), "modes": _lists(im.modes), "sigma": _lists(im.sigma)}
        if im.modes_negative is not None:
            d["modes_negative"] = _lists(im.modes_negative)
            d["sigma_negative"] = _lists(im.sigma_negative)
        doc["imitation"] = d
    if c.correspondence is not None:
        doc["correspondence"] = {"pairs": [[str(a), str(b)] for a, b in c.correspondence]}
    return doc


def _sketch_dict(s: Sketch) -> dict:
    d = {"slot": s.slot, "landmarks": _lists(s.landmarks), "background": s.background}
    if s.edited is not None:
        d["edited"] = bool(s.edited)
    return d


def write_character(path, c: Character) -> None:
    """Write a ``mimic.character`` JSON file atomically (checked first).

    Examples
    --------
    See :func:`read_character`.
    """
    C.write_json_checked(path, _to_dict(c), character_from_dict)
