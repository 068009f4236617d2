"""3D characters: a mesh whose vertices are the landmarks (``dims = 3``).

The mean mesh and its 2m targets are read with trimesh (OBJ, PLY, GLB/glTF,
STL, OFF).  Targets live in one folder, one file per slot, named
``plus<k>.<ext>`` and ``minus<k>.<ext>`` for ``k = 1 … m`` (e.g.
``plus1.obj``, ``minus1.obj``, ``plus2.obj`` …); every target has the mean's
vertices in the same order.  Without targets they are pre-filled from the
face model as for 2D characters (`modeler.prefill`), by a 2D warp of the
vertices' ``(x, -y)`` (meshes are y-up, the face model is y-down); ``z`` is
left as it is.

A .glb/.gltf head given without a targets folder brings its targets as morph
targets (Blender's shape keys); `modeler.gltf` reads those, and writes the
animated .glb of ``modeler render``.
"""

import re
from pathlib import Path

import numpy as np

from .errors import ModelerError
from .prefill import prefill_sketches

__all__ = [
    "MAX_VERTICES",
    "MESH_SUFFIXES",
    "load_mesh",
    "decimate_mesh",
    "find_targets",
    "load_targets",
    "prefill_mesh",
    "mesh_view",
]

#: Meshes above this many vertices are decimated (no targets) or refused.
MAX_VERTICES = 5000
#: File endings read as meshes.
MESH_SUFFIXES = (".obj", ".ply", ".glb", ".gltf", ".stl", ".off")
_TARGET = re.compile(r"(plus|minus)(\d+)$")


def load_mesh(path):
    """Read a triangle mesh, keeping its vertex order.

    Parameters
    ----------
    path : path-like
        OBJ, PLY, GLB/glTF, STL or OFF.  A scene of several meshes is merged.

    Returns
    -------
    vertices : (V, 3) float64 ndarray
    faces : (F, 3) int64 ndarray

    Raises
    ------
    ModelerError
        A missing file, an unknown ending, or a file with no triangles.

    Examples
    --------
    >>> import os, tempfile, trimesh
    >>> p = os.path.join(tempfile.mkdtemp(), "box.ply")
    >>> _ = trimesh.creation.box().export(p)
    >>> v, f = load_mesh(p)
    >>> v.shape, f.shape
    ((8, 3), (12, 3))
    """
    import trimesh

    p = Path(path)
    if not p.is_file():
        raise ModelerError(f"{path}: no such file")
    if p.suffix.lower() not in MESH_SUFFIXES:
        raise ModelerError(f"{path}: not a mesh file (expected one of {', '.join(MESH_SUFFIXES)})")
    try:
        mesh = trimesh.load(str(p), force="mesh", process=False)
    except Exception as exc:  # trimesh raises many kinds for bad files
        raise ModelerError(f"{path}: cannot read the mesh ({exc})") from None
    v = np.asarray(getattr(mesh, "vertices", np.zeros((0, 3))), dtype=np.float64)
    f = np.asarray(getattr(mesh, "faces", np.zeros((0, 3))), dtype=np.int64)
    if v.ndim != 2 or v.shape[1] != 3 or len(v) < 3 or f.ndim != 2 or f.shape[1] != 3 or len(f) < 1:
        raise ModelerError(f"{path}: no triangles in the file")
    if not np.all(np.isfinite(v)):
        raise ModelerError(f"{path}: vertex coordinates are not all finite")
    return v, f


def decimate_mesh(vertices, faces, max_vertices=MAX_VERTICES):
    """Reduce a mesh to about `max_vertices` vertices (quadric decimation).

    Uses VTK (through pyvista); the vertices change, so a decimated mesh no
    longer matches targets made for the original.

    Returns
    -------
    vertices : (V', 3) ndarray
    faces : (F', 3) ndarray

    Examples
    --------
    >>> import trimesh
    >>> s = trimesh.creation.icosphere(3)
    >>> v, f = decimate_mesh(s.vertices, s.faces, 200)
    >>> len(v) <= 200 < len(s.vertices)
    True
    """
    import pyvista as pv

    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    if len(v) <= max_vertices:
        return v, f
    poly = pv.PolyData(v, np.hstack([np.full((len(f), 1), 3), f]).ravel())
    reduction = 1.0 - 0.95 * max_vertices / len(v)
    out = poly.decimate(reduction).triangulate().clean()
    nv = np.asarray(out.points, dtype=np.float64)
    nf = np.asarray(out.faces).reshape(-1, 4)[:, 1:].astype(np.int64)
    return nv, nf


def find_targets(folder, m):
    """The target files of a folder, by slot.

    Parameters
    ----------
    folder : path-like
        Holds ``plus<k>.<ext>`` and ``minus<k>.<ext>``, k = 1 … m.
    m : int

    Returns
    -------
    plus, minus : list of Path
        ``plus[k-1]`` is the file of slot ``+k``.
    extra : list of str
        Target-like names for modes beyond m (ignored; for a warning).

    Raises
    ------
    ModelerError
        A missing folder, missing slots (all named), or one slot in two files.

    Examples
    --------
    >>> import os, tempfile
    >>> d = tempfile.mkdtemp()
    >>> for n in ("plus1.obj", "minus1.obj", "plus2.obj", "minus2.obj"):
    ...     _ = open(os.path.join(d, n), "w")
    >>> p, q, extra = find_targets(d, 1)
    >>> [x.name for x in p + q], extra
    (['plus1.obj', 'minus1.obj'], ['minus2.obj', 'plus2.obj'])
    """
    d = Path(folder)
    if not d.is_dir():
        raise ModelerError(f"{folder}: no such folder")
    slots = {}
    for f in sorted(d.iterdir()):
        if f.suffix.lower() not in MESH_SUFFIXES:
            continue
        mt = _TARGET.fullmatch(f.stem.lower())
        if not mt:
            continue
        key = (mt.group(1), int(mt.group(2)))
        if key in slots:
            raise ModelerError(f"{folder}: slot {key[0]}{key[1]} given twice ({slots[key].name} and {f.name})")
        slots[key] = f
    want = [(s, k) for k in range(1, m + 1) for s in ("plus", "minus")]
    missing = [f"{s}{k}" for s, k in want if (s, k) not in slots]
    if missing:
        raise ModelerError(
            f"{folder}: the model has m = {m} modes, so 2m = {2 * m} targets "
            f"plus1 … plus{m}, minus1 … minus{m} are needed; missing "
            f"{', '.join(missing)}"
        )
    extra = sorted(f.name for (s, k), f in slots.items() if k > m)
    return ([slots[("plus", k)] for k in range(1, m + 1)], [slots[("minus", k)] for k in range(1, m + 1)], extra)


def load_targets(folder, m, vertex_count):
    """Read the 2m targets; each must have `vertex_count` vertices.

    Returns
    -------
    x_plus, x_minus : (m, V, 3) ndarray
    extra : list of str
        As for `find_targets`.

    Examples
    --------
    >>> import os, tempfile, trimesh
    >>> d = tempfile.mkdtemp(); b = trimesh.creation.box()
    >>> for n in ("plus1.ply", "minus1.ply"):
    ...     _ = b.export(os.path.join(d, n))
    >>> xp, xm, _ = load_targets(d, 1, 8)
    >>> xp.shape
    (1, 8, 3)
    """
    plus, minus, extra = find_targets(folder, m)
    out = []
    for files in (plus, minus):
        arrs = []
        for f in files:
            v, _ = load_mesh(f)
            if len(v) != vertex_count:
                raise ModelerError(
                    f"{f}: has {len(v)} vertices, the mean mesh has "
                    f"{vertex_count} (targets must keep the mean's vertices, "
                    f"in order)"
                )
            arrs.append(v)
        out.append(np.stack(arrs) if arrs else np.zeros((0, vertex_count, 3)))
    return out[0], out[1], extra


def mesh_view(vertices):
    """The vertices as 2D image-like points ``(x, -y)`` (y down, as faces).

    Examples
    --------
    >>> print(mesh_view([[1.0, 2.0, 3.0]]))
    [[ 1. -2.]]
    """
    v = np.asarray(vertices, dtype=np.float64)
    return np.stack([v[:, 0], -v[:, 1]], axis=1)


def prefill_mesh(vertices, face_mean, face_modes, face_sigma, correspondence, k=3.0):
    """Targets at ``e_i = ±kσ_i`` for a mesh, carried over from the face.

    The 2D warp of `modeler.prefill.prefill_sketches` on the vertices'
    ``(x, -y)``; z is unchanged.

    Parameters
    ----------
    vertices : (V, 3) array_like
    face_mean, face_modes, face_sigma : arrays
        The expression model's ``v̄``, ``ṽ_i`` and ``σ_i``.
    correspondence : Correspondence
        Over vertex indices (see `modeler.prefill.resolve_correspondence`).

    Returns
    -------
    x_plus, x_minus : (m, V, 3) ndarray

    Examples
    --------
    >>> import numpy as np
    >>> from modeler.prefill import resolve_correspondence
    >>> rng = np.random.default_rng(0)
    >>> mean = rng.normal(size=(6, 2)); mode = rng.normal(size=(1, 6, 2))
    >>> verts = np.column_stack([mean[:, 0], -mean[:, 1], np.ones(6)])
    >>> corr = resolve_correspondence(list("abcdef"), list("abcdef"))
    >>> xp, xm = prefill_mesh(verts, mean, mode, [0.1], corr)
    >>> xp.shape, bool(np.allclose(xp[0][:, 2], 1.0))
    ((1, 6, 3), True)
    """
    v = np.asarray(vertices, dtype=np.float64)
    view = mesh_view(v)
    xp2, xm2 = prefill_sketches(view, face_mean, face_modes, face_sigma, correspondence, k=k)

    def back(s2):
        out = np.repeat(v[None], len(s2), axis=0)
        out[:, :, 0] = s2[:, :, 0]
        out[:, :, 1] = -s2[:, :, 1]
        return out

    return back(xp2), back(xm2)
