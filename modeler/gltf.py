"""glTF 2.0 characters: a head with morph targets in, an animated head out.

The one place the suite reads and writes glTF (with pygltflib); see formats/SPEC.md,
"glTF characters".

Reading (`read_morph_mesh`): the mesh that has morph targets (Blender's shape
keys), its primitives merged, in the world frame of the node that holds it; the
base mesh (all weights 0) is the character's mean, each target is a slot
(``+1``, ``-1``, …) by its name in ``mesh.extras.targetNames`` or by a
target-name -> slot table.  Vertices identical in the base and every target
(exporters split them at UV seams) are merged.

Writing (`write_animation`): the character's mean as the base mesh, one morph
target per slot (``+k`` and ``-k``: the imitation's displacement at
``e_k = ±3σ^V_k``), animated weights in [0, 1] that reproduce the imitation
row by row, and the head's roll and scale from the track's pose columns.

Axes and units: glTF is y-up, metres, +z the front; a 3D character is y-up with
z towards the viewer already (SPEC "character", Axes), so `to_gltf` and
`from_gltf` are the one conversion, and it leaves the numbers as they are: the
mesh's units are taken to be metres.
"""

import base64
import json
import re
import warnings
from pathlib import Path

import numpy as np

from . import _formats
from .errors import ModelerError

__all__ = ["MorphMesh", "read_morph_mesh", "resolve_slots", "read_target_slots", "animation_weights", "write_animation"]

_SLOT = re.compile(r"([+-])([1-9]\d*)$")
_COMPONENTS = {5120: ("b", 1), 5121: ("B", 1), 5122: ("h", 2), 5123: ("H", 2), 5125: ("I", 4), 5126: ("f", 4)}
_NORMALISE = {5120: 127.0, 5121: 255.0, 5122: 32767.0, 5123: 65535.0}
_WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}


def to_gltf(vertices):
    """A character's vertices (y-up, z towards the viewer) in glTF's frame:
    the same numbers (y-up, +z front, metres)."""
    return np.asarray(vertices, dtype=np.float64)


def from_gltf(vertices):
    """glTF vertices in a character's frame (the inverse of `to_gltf`)."""
    return np.asarray(vertices, dtype=np.float64)


class MorphMesh:
    """A mesh and its named morph targets, read from a glTF file.

    Attributes
    ----------
    vertices : (V, 3) ndarray
        The base mesh (weights 0), in the character's frame.
    faces : (F, 3) int64 ndarray
    target_names : list of str
    targets : (T, V, 3) ndarray
        Each target's *shape* (base + its displacement), not the displacement.
    """

    def __init__(self, vertices, faces, target_names, targets):
        self.vertices, self.faces, self.target_names, self.targets = vertices, faces, target_names, targets


# ------------------------------------------------------------------ reading


def _load(path):
    import pygltflib

    p = Path(path)
    if not p.is_file():
        raise ModelerError(f"{path}: no such file")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # pygltflib warns, then fails, on what it cannot read
            g = pygltflib.GLTF2().load(str(p))
    except Exception as exc:  # pygltflib raises many kinds for bad files
        raise ModelerError(f"{path}: cannot read the glTF file ({type(exc).__name__}: {exc})") from None
    if g is None:
        raise ModelerError(f"{path}: cannot read the glTF file")
    return g


def _buffers(g, path):
    out = []
    for i, b in enumerate(g.buffers):
        if b.uri is None:
            data = g.binary_blob()
            if data is None:
                raise ModelerError(f"{path}: buffers[{i}] has no uri and the file has no binary chunk")
        elif b.uri.startswith("data:"):
            try:
                data = base64.b64decode(b.uri.split(",", 1)[1])
            except Exception:
                raise ModelerError(f"{path}: buffers[{i}]: the data URI is not base64") from None
        else:
            f = Path(path).parent / b.uri
            if not f.is_file():
                raise ModelerError(f"{path}: buffers[{i}]: {b.uri} not found beside the file")
            data = f.read_bytes()
        if len(data) < b.byteLength:
            raise ModelerError(f"{path}: buffers[{i}] holds {len(data)} bytes, byteLength is {b.byteLength}")
        out.append(data)
    return out


def _view_array(g, bufs, path, view_index, offset, count, ctype, width, what):
    try:
        view = g.bufferViews[view_index]
        fmt, size = _COMPONENTS[ctype]
        data = bufs[view.buffer]
    except (IndexError, KeyError, TypeError):
        raise ModelerError(f"{path}: {what}: bad bufferView, buffer or componentType") from None
    stride = view.byteStride or size * width
    start = (view.byteOffset or 0) + (offset or 0)
    need = (count - 1) * stride + size * width if count else 0
    if offset + need > view.byteLength or start + need > len(data):
        raise ModelerError(f"{path}: {what}: {count} elements run past the end of bufferViews[{view_index}]")
    arr = np.ndarray(
        (count, width), dtype=np.dtype(fmt).newbyteorder("<"), buffer=data, offset=start, strides=(stride, size)
    )
    return arr.astype(np.float64 if fmt == "f" else np.int64)


def _accessor(g, bufs, path, index, what):
    """An accessor's elements as a (count, width) array (sparse accessors too)."""
    try:
        a = g.accessors[index]
        width = _WIDTH[a.type]
    except (IndexError, KeyError, TypeError):
        raise ModelerError(f"{path}: {what}: no accessor {index}") from None
    if a.bufferView is None:
        arr = np.zeros((a.count, width))
    else:
        arr = _view_array(g, bufs, path, a.bufferView, a.byteOffset or 0, a.count, a.componentType, width, what)
    if a.sparse is not None:
        s = a.sparse
        idx = _view_array(
            g, bufs, path, s.indices.bufferView, s.indices.byteOffset or 0, s.count, s.indices.componentType, 1, what
        )[:, 0]
        val = _view_array(
            g, bufs, path, s.values.bufferView, s.values.byteOffset or 0, s.count, a.componentType, width, what
        )
        if np.any(idx < 0) or np.any(idx >= a.count):
            raise ModelerError(f"{path}: {what}: sparse indices outside 0 … {a.count - 1}")
        arr = arr.astype(np.float64)
        arr[idx] = val
    if a.normalized and a.componentType in _NORMALISE:
        arr = np.maximum(arr / _NORMALISE[a.componentType], -1.0)
    return arr


def _node_matrices(g):
    """World matrix of each node (4×4), from the scene graph."""

    def local(n):
        if n.matrix is not None:
            return np.asarray(n.matrix, dtype=np.float64).reshape(4, 4).T
        t = np.eye(4)
        if n.translation is not None:
            t[:3, 3] = n.translation
        r = np.eye(4)
        if n.rotation is not None:
            x, y, z, w = n.rotation
            r[:3, :3] = [
                [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
            ]
        s = np.eye(4)
        if n.scale is not None:
            s[:3, :3] = np.diag(n.scale)
        return t @ r @ s

    world = {}
    parent = {c: i for i, n in enumerate(g.nodes) for c in (n.children or [])}
    for i in range(len(g.nodes)):
        chain, j = [], i
        while j is not None and j not in world and len(chain) <= len(g.nodes):
            chain.append(j)
            j = parent.get(j)
        m = world[j] if j is not None and j in world else np.eye(4)
        for k in reversed(chain):
            m = m @ local(g.nodes[k])
            world[k] = m
    return world


def read_morph_mesh(path):
    """The mesh with morph targets of a .glb or .gltf file.

    Returns
    -------
    MorphMesh

    Raises
    ------
    ModelerError
        An unreadable file, no mesh with morph targets (or several), targets
        without names, primitives that are not triangles or disagree on their
        targets, bounds broken.
    """
    g = _load(path)
    bufs = _buffers(g, path)
    with_targets = [i for i, m in enumerate(g.meshes) if any(p.targets for p in m.primitives)]
    if not with_targets:
        raise ModelerError(
            f"{path}: no morph targets (no mesh has primitives[].targets); export the head with its shape keys, "
            f"or give it as OBJ or PLY to pre-fill the targets from the face model"
        )
    if len(with_targets) > 1:
        names = ", ".join(repr(g.meshes[i].name or f"meshes[{i}]") for i in with_targets)
        raise ModelerError(f"{path}: {len(with_targets)} meshes have morph targets ({names}); keep one head per file")
    mi = with_targets[0]
    mesh = g.meshes[mi]
    n_targets = len(mesh.primitives[0].targets or [])
    names = (mesh.extras or {}).get("targetNames") if isinstance(mesh.extras, dict) else None
    if not isinstance(names, list) or len(names) != n_targets or not all(isinstance(n, str) for n in names):
        raise ModelerError(
            f"{path}: meshes[{mi}]: its {n_targets} morph targets have no names (mesh.extras.targetNames, as "
            f"Blender writes the shape keys' names); name them +1, -1, … or give --target-slots"
        )
    verts, faces, targets = [], [], []
    base = 0
    for pi, prim in enumerate(mesh.primitives):
        what = f"meshes[{mi}].primitives[{pi}]"
        if prim.mode not in (None, 4):
            raise ModelerError(f"{path}: {what}: mode {prim.mode}, only triangles (4) are read")
        if len(prim.targets or []) != n_targets:
            raise ModelerError(
                f"{path}: {what}: has {len(prim.targets or [])} morph targets, primitives[0] has {n_targets}"
            )
        if prim.attributes.POSITION is None:
            raise ModelerError(f"{path}: {what}: no POSITION")
        v = _accessor(g, bufs, path, prim.attributes.POSITION, f"{what}.POSITION")
        if v.shape[1] != 3:
            raise ModelerError(f"{path}: {what}.POSITION: expected VEC3")
        if prim.indices is None:
            f = np.arange(len(v) - len(v) % 3)
        else:
            f = _accessor(g, bufs, path, prim.indices, f"{what}.indices")[:, 0].astype(np.int64)
        if len(f) % 3 or len(f) == 0:
            raise ModelerError(f"{path}: {what}: {len(f)} indices, not a whole number of triangles")
        if f.min() < 0 or f.max() >= len(v):
            raise ModelerError(f"{path}: {what}.indices: index {int(f.max())} beyond its {len(v)} vertices")
        tv = []
        for ti, t in enumerate(prim.targets):
            pos = t.get("POSITION") if isinstance(t, dict) else getattr(t, "POSITION", None)
            if pos is None:
                d = np.zeros_like(v)
            else:
                d = _accessor(g, bufs, path, pos, f"{what}.targets[{ti}] ({names[ti]!r}).POSITION")
                if d.shape != v.shape:
                    raise ModelerError(
                        f"{path}: {what}.targets[{ti}] ({names[ti]!r}): has {len(d)} vertices, the base mesh has {len(v)}"
                    )
            tv.append(v + d)
        verts.append(v)
        faces.append(f.reshape(-1, 3) + base)
        targets.append(np.stack(tv) if tv else np.zeros((0,) + v.shape))
        base += len(v)
    v = np.vstack(verts)
    f = np.vstack(faces)
    t = np.concatenate(targets, axis=1)
    node = next((i for i, n in enumerate(g.nodes) if n.mesh == mi), None)
    if node is not None:
        w = _node_matrices(g)[node]
        v = v @ w[:3, :3].T + w[:3, 3]
        t = t @ w[:3, :3].T + w[:3, 3]
    if not (np.all(np.isfinite(v)) and np.all(np.isfinite(t))):
        raise ModelerError(f"{path}: vertex coordinates are not all finite")
    # Merge vertices the exporter split (same place in the base and every target).
    key = np.concatenate([v[:, None], np.moveaxis(t, 0, 1)], axis=1).reshape(len(v), -1)
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    order = np.argsort(first)
    remap = np.empty(len(order), dtype=np.int64)
    remap[order] = np.arange(len(order))
    keep = first[order]
    f = remap[np.asarray(inverse).ravel()][f]
    return MorphMesh(from_gltf(v[keep]), f, list(names), from_gltf(t[:, keep]))


def read_target_slots(path):
    """A target-name -> slot table: JSON ``{"Smile": "+1", "Frown": "-1", …}``."""
    p = Path(path)
    try:
        doc = json.loads(p.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ModelerError(f"{path}: cannot read ({exc.strerror or exc})") from None
    except ValueError as exc:
        raise ModelerError(f"{path}: not JSON ({exc})") from None
    if not isinstance(doc, dict) or not all(isinstance(k, str) and isinstance(s, str) for k, s in doc.items()):
        raise ModelerError(f'{path}: expected an object of target name -> slot, e.g. {{"Smile": "+1"}}')
    for k, s in doc.items():
        if not _SLOT.fullmatch(s):
            raise ModelerError(f"{path}: {k!r}: {s!r} is not a slot (+1, -1, … +m, -m)")
    return doc


def resolve_slots(names, m, source, table=None):
    """Which target is which slot.

    Parameters
    ----------
    names : list of str
        The targets' names.
    m : int
        The model's modes.
    source : str
        The file, for messages.
    table : dict, optional
        Target name -> slot (`read_target_slots`); targets not in it are ignored.

    Returns
    -------
    plus, minus : list of int
        ``plus[k-1]`` is the index of slot ``+k``'s target.
    ignored : list of str
        Targets left out (beyond m, or not in `table`).

    Examples
    --------
    >>> resolve_slots(["-1", "+1", "+2", "-2"], 1, "h.glb")
    ([1], [0], ['+2', '-2'])
    """
    slots, ignored = {}, []
    for i, n in enumerate(names):
        if table is not None:
            if n not in table:
                ignored.append(n)
                continue
            slot = table[n]
        else:
            slot = n.strip()
            if not _SLOT.fullmatch(slot):
                raise ModelerError(
                    f"{source}: morph target {n!r} is not a slot (name the targets +1, -1, … +{m}, -{m}, "
                    f"or tie them to slots with --target-slots)"
                )
        mt = _SLOT.fullmatch(slot)
        k = int(mt.group(2))
        if k > m:
            ignored.append(n)
            continue
        if slot in slots:
            raise ModelerError(f"{source}: slot {slot} given twice (targets {names[slots[slot]]!r} and {n!r})")
        slots[slot] = i
    missing = [f"{s}{k}" for k in range(1, m + 1) for s in "+-" if f"{s}{k}" not in slots]
    if missing:
        raise ModelerError(
            f"{source}: the model has m = {m} modes, so 2m = {2 * m} morph targets +1, -1, … +{m}, -{m} are "
            f"needed; missing {', '.join(missing)}"
        )
    return [slots[f"+{k}"] for k in range(1, m + 1)], [slots[f"-{k}"] for k in range(1, m + 1)], ignored


# ------------------------------------------------------------------ writing


def animation_weights(character, e, success=None, eigenvalues=None, k=3.0):
    """Per track row, the weights of the 2m targets ``+1, -1, … +m, -m``.

    ``w(+i) = max(0, z_i) / k`` and ``w(-i) = max(0, -z_i) / k`` with
    ``z_i = e_i / σ^V_i`` clamped to ``±k``; a lost row repeats the last good
    one (all 0 before the first).  With the targets of `write_animation` the
    mesh is the imitation of `modeler.render.track_shapes` exactly.

    Returns
    -------
    (F, 2m) ndarray
        In [0, 1].

    Examples
    --------
    >>> import numpy as np, mimic_formats as mf
    >>> imi = mf.Imitation(np.zeros((1, 3)), np.ones((1, 1, 3)), np.array([1.0]))
    >>> ch = mf.Character("x", 3, (9.0, 9.0), mf.ModelRef("m.npz", 1, "paper38",
    ...                   np.array([4.0])), ["v0"], [], [], None, imi)
    >>> animation_weights(ch, [[3.0], [np.nan], [-100.0]]).tolist()
    [[0.5, 0.0], [0.5, 0.0], [0.0, 1.0]]
    """
    lam = np.asarray(character.model.eigenvalues if eigenvalues is None else eigenvalues, dtype=np.float64)
    e = np.asarray(e, dtype=np.float64)
    lost = ~np.all(np.isfinite(e), axis=1)
    if success is not None:
        lost |= ~np.asarray(success, dtype=bool)
    out = np.zeros((len(e), 2 * len(lam)))
    last = np.zeros(2 * len(lam))
    for t in range(len(e)):
        if not lost[t]:
            z = np.clip(e[t] / np.sqrt(lam), -k, k)
            last = np.empty(2 * len(lam))
            last[0::2] = np.maximum(z, 0.0) / k
            last[1::2] = np.maximum(-z, 0.0) / k
        out[t] = last
    return out


def _target_displacements(character, k=3.0):
    """The 2m displacements ``+1, -1, …``: the imitation at ``z_i = ±k``."""
    im = character.imitation
    modes = np.asarray(im.modes, dtype=np.float64)
    sigma = np.asarray(im.sigma, dtype=np.float64)
    neg_modes = modes if im.modes_negative is None else np.asarray(im.modes_negative, dtype=np.float64)
    neg_sigma = sigma if im.sigma_negative is None else np.asarray(im.sigma_negative, dtype=np.float64)
    out = []
    for i in range(len(sigma)):
        out += [k * sigma[i] * modes[i], -k * neg_sigma[i] * neg_modes[i]]
    return out


class _Blob:
    """The binary chunk and its buffer views / accessors, built up in order."""

    def __init__(self, g):
        self.g, self.data = g, bytearray()

    def add(self, arr, ctype, atype, target=None, bounds=False):
        import pygltflib

        arr = np.ascontiguousarray(arr, dtype=np.float32 if ctype == 5126 else np.uint32)
        while len(self.data) % 4:
            self.data.append(0)
        self.g.bufferViews.append(
            pygltflib.BufferView(buffer=0, byteOffset=len(self.data), byteLength=arr.nbytes, target=target)
        )
        self.data += arr.astype(arr.dtype.newbyteorder("<")).tobytes()
        rows = arr.reshape(len(arr), -1)
        acc = pygltflib.Accessor(
            bufferView=len(self.g.bufferViews) - 1, componentType=ctype, count=len(rows), type=atype
        )
        if bounds:
            acc.min = [float(x) for x in rows.min(axis=0)]
            acc.max = [float(x) for x in rows.max(axis=0)]
        self.g.accessors.append(acc)
        return len(self.g.accessors) - 1


def write_animation(path, character, weights, times, roll=None, scale=None):
    """Write the character's head animated by per-row target weights as a .glb.

    Parameters
    ----------
    path : path-like
        Written atomically.
    character : mimic_formats.Character
        ``dims = 3``, with its mesh and imitation model.
    weights : (F, 2m) array_like
        From `animation_weights`.
    times : (F,) array_like
        Seconds, increasing.
    roll, scale : (F,) array_like, optional
        The head's roll (radians, clockwise on screen) and scale
        (`modeler.render.pose_transforms`), about the mean's centre.

    The file: node ``head`` (at the mean's centre; rotation and scale
    animated) with child ``mesh`` (the mesh, moved back by the centre); the
    mesh's targets ``+1, -1, …`` are named in ``mesh.extras.targetNames``.
    """
    import pygltflib

    im = character.imitation
    base = to_gltf(im.mean)
    faces = np.asarray(character.mesh, dtype=np.int64)
    disp = [to_gltf(d) for d in _target_displacements(character)]
    names = [f"{s}{i + 1}" for i in range(len(disp) // 2) for s in "+-"]
    weights = np.asarray(weights, dtype=np.float64)
    times = np.asarray(times, dtype=np.float64)
    n = len(times)
    if weights.shape != (n, len(disp)):
        raise ModelerError(f"weights: expected {n} x {len(disp)}, found {weights.shape}")
    centre = base.mean(axis=0)
    g = pygltflib.GLTF2(asset=pygltflib.Asset(version="2.0", generator="mimic modeler render"))
    g.extensionsUsed = []
    blob = _Blob(g)
    pos = blob.add(base, 5126, "VEC3", target=34962, bounds=True)
    idx = blob.add(faces.ravel(), 5125, "SCALAR", target=34963)
    tgts = [{"POSITION": blob.add(d, 5126, "VEC3", target=34962, bounds=True)} for d in disp]
    prim = pygltflib.Primitive(attributes=pygltflib.Attributes(POSITION=pos), indices=idx, mode=4, targets=tgts)
    g.meshes.append(
        pygltflib.Mesh(name=character.name, primitives=[prim], weights=[0.0] * len(disp), extras={"targetNames": names})
    )
    g.nodes.append(pygltflib.Node(name="head", translation=[float(x) for x in centre], children=[1]))
    g.nodes.append(pygltflib.Node(name="mesh", mesh=0, translation=[float(-x) for x in centre]))
    g.scenes.append(pygltflib.Scene(name=character.name, nodes=[0]))
    g.scene = 0
    if n:
        t_in = blob.add(times, 5126, "SCALAR", bounds=True)
        samplers, channels = [], []

        def channel(values, atype, node, path_):
            samplers.append(
                pygltflib.AnimationSampler(input=t_in, output=blob.add(values, 5126, atype), interpolation="LINEAR")
            )
            channels.append(
                pygltflib.AnimationChannel(
                    sampler=len(samplers) - 1, target=pygltflib.AnimationChannelTarget(node=node, path=path_)
                )
            )

        if disp:
            channel(weights.ravel(), "SCALAR", 1, "weights")
        if roll is not None:
            half = -np.asarray(roll, dtype=np.float64) / 2.0  # clockwise on screen, y up: about -z
            quat = np.column_stack([np.zeros(n), np.zeros(n), np.sin(half), np.cos(half)])
            channel(quat, "VEC4", 0, "rotation")
        if scale is not None:
            channel(np.repeat(np.asarray(scale, dtype=np.float64)[:, None], 3, axis=1), "VEC3", 0, "scale")
        if channels:
            g.animations.append(pygltflib.Animation(name="track", samplers=samplers, channels=channels))
    g.buffers.append(pygltflib.Buffer(byteLength=len(blob.data)))
    g.set_binary_blob(bytes(blob.data))
    try:
        data = b"".join(g.save_to_bytes())
    except Exception as exc:
        raise ModelerError(f"{path}: cannot encode the glTF file ({exc})") from None
    _formats.get("atomic_write_bytes")(path, data)
    return data
