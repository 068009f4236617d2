"""glTF characters: ``character3d HEAD.glb`` (morph targets) and ``render … -o anim.glb``."""

import io
import json
from pathlib import Path

import mimic_formats as mf
import numpy as np
import pygltflib
import pytest

from modeler.cli import main
from modeler.gltf import _accessor, _Blob, _buffers
from modeler.render import pose_transforms, track_shapes

ROOT = Path(__file__).resolve().parents[2]
MODEL = ROOT / "assets" / "default" / "model.npz"
M = mf.read_expression_model(MODEL).m


def run(*argv):
    out, err = io.StringIO(), io.StringIO()
    rc = main([str(a) for a in argv], out=out, err=err)
    return rc, out.getvalue(), err.getvalue()


def head():
    """A tiny head: an icosphere (42 vertices), y-up, metres."""
    import trimesh

    s = trimesh.creation.icosphere(1, radius=0.1)
    return np.asarray(s.vertices, dtype=np.float64), np.asarray(s.faces, dtype=np.int64)


def displacements(v, m, seed=0):
    rng = np.random.default_rng(seed)
    return {f"{s}{k}": rng.normal(size=v.shape) * 0.01 / k for k in range(1, m + 1) for s in "+-"}


def write_head(path, v, f, targets, names=None, node=None, sparse=(), split=False):
    """A .glb as Blender writes one: a mesh with morph targets (displacements)
    and their names in mesh.extras.targetNames.  `targets`: name -> (V, 3).
    A name ending in .gltf: JSON with the buffer beside it (NAME.bin).
    `split`: two primitives (two materials), each with all the vertices."""
    g = pygltflib.GLTF2(asset=pygltflib.Asset(version="2.0"))
    blob = _Blob(g)
    add = blob.add

    def add_sparse(d):
        nz = np.flatnonzero(np.any(d != 0, axis=1))
        iv = add(nz, 5125, "SCALAR")
        vv = add(d[nz], 5126, "VEC3")
        a = pygltflib.Accessor(
            componentType=5126,
            count=len(d),
            type="VEC3",
            min=d.min(0).tolist(),
            max=d.max(0).tolist(),
            sparse=pygltflib.Sparse(
                count=len(nz),
                indices=pygltflib.AccessorSparseIndices(bufferView=g.accessors[iv].bufferView, componentType=5125),
                values=pygltflib.AccessorSparseValues(bufferView=g.accessors[vv].bufferView),
            ),
        )
        g.accessors.append(a)
        return len(g.accessors) - 1

    pos = add(v, 5126, "VEC3", bounds=True)
    tg = [
        {"POSITION": add_sparse(np.asarray(d)) if n in sparse else add(d, 5126, "VEC3", bounds=True)}
        for n, d in targets.items()
    ]
    parts = [f[: len(f) // 2], f[len(f) // 2 :]] if split else [f]
    prims = [
        pygltflib.Primitive(
            attributes=pygltflib.Attributes(POSITION=pos), indices=add(part.ravel(), 5125, "SCALAR"), targets=tg or None
        )
        for part in parts
    ]
    extras = {"targetNames": list(targets) if names is None else names} if targets else {}
    g.meshes.append(pygltflib.Mesh(name="Head", primitives=prims, extras=extras))
    g.nodes.append(node or pygltflib.Node(name="Head", mesh=0))
    g.scenes.append(pygltflib.Scene(nodes=[0]))
    g.scene = 0
    if str(path).endswith(".gltf"):
        bin_path = Path(path).with_suffix(".bin")
        bin_path.write_bytes(bytes(blob.data))
        g.buffers.append(pygltflib.Buffer(byteLength=len(blob.data), uri=bin_path.name))
        g.save_json(str(path))
        return
    g.buffers.append(pygltflib.Buffer(byteLength=len(blob.data)))
    g.set_binary_blob(bytes(blob.data))
    g.save_binary(str(path))


# ------------------------------------------------------- structural validation


def validate(path):
    """The glTF 2.0 rules a file must keep to load anywhere: every index in
    range, every accessor inside its view and every view inside its buffer,
    POSITION min/max present and right, morph targets matching their base,
    animation samplers' input and output counts, increasing key times."""
    g = pygltflib.GLTF2().load(str(path))
    assert g.asset.version == "2.0"
    blob = g.binary_blob()
    assert len(g.buffers) == 1 and g.buffers[0].uri is None and g.buffers[0].byteLength <= len(blob)
    for i, bv in enumerate(g.bufferViews):
        assert 0 <= bv.buffer < len(g.buffers), i
        assert (bv.byteOffset or 0) + bv.byteLength <= g.buffers[bv.buffer].byteLength, f"bufferViews[{i}]"
    size = {5120: 1, 5121: 1, 5122: 2, 5123: 2, 5125: 4, 5126: 4}
    width = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}
    for i, a in enumerate(g.accessors):
        assert a.count >= 1, f"accessors[{i}]"
        bv = g.bufferViews[a.bufferView]
        elem = size[a.componentType] * width[a.type]
        stride = bv.byteStride or elem
        assert (a.byteOffset or 0) % size[a.componentType] == 0
        assert ((bv.byteOffset or 0) + (a.byteOffset or 0)) % size[a.componentType] == 0
        assert (a.byteOffset or 0) + stride * (a.count - 1) + elem <= bv.byteLength, f"accessors[{i}] past its view"
    bufs = _buffers(g, path)
    data = lambda i: _accessor(g, bufs, path, i, f"accessors[{i}]")

    def check_bounds(i):
        a = g.accessors[i]
        assert a.min is not None and a.max is not None, f"accessors[{i}]: POSITION needs min and max"
        x = data(i).astype(np.float32)
        assert np.allclose(a.min, x.min(0), atol=1e-6) and np.allclose(a.max, x.max(0), atol=1e-6)

    n_targets = {}
    for mi, mesh in enumerate(g.meshes):
        for p in mesh.primitives:
            assert p.mode in (None, 4)
            nv = g.accessors[p.attributes.POSITION].count
            check_bounds(p.attributes.POSITION)
            ix = data(p.indices)[:, 0]
            assert len(ix) % 3 == 0 and ix.min() >= 0 and ix.max() < nv
            for t in p.targets or []:
                assert g.accessors[t["POSITION"]].count == nv
                check_bounds(t["POSITION"])
            n_targets[mi] = len(p.targets or [])
        if mesh.weights is not None:
            assert len(mesh.weights) == n_targets[mi]
        names = (mesh.extras or {}).get("targetNames")
        assert names is None or len(names) == n_targets[mi]
    for node in g.nodes:
        assert node.mesh is None or 0 <= node.mesh < len(g.meshes)
        assert all(0 <= c < len(g.nodes) for c in node.children or [])
    per = {"translation": ("VEC3", 1), "rotation": ("VEC4", 1), "scale": ("VEC3", 1)}
    for an in g.animations:
        for s in an.samplers:
            t_in = g.accessors[s.input]
            assert t_in.type == "SCALAR" and t_in.min is not None and t_in.max is not None
            t = data(s.input)[:, 0]
            assert np.all(np.diff(t) > 0) and np.isclose(t_in.min[0], t[0]) and np.isclose(t_in.max[0], t[-1])
            assert s.interpolation in ("LINEAR", "STEP", "CUBICSPLINE")
        for c in an.channels:
            s = an.samplers[c.sampler]
            node = g.nodes[c.target.node]
            out = g.accessors[s.output]
            n_in = g.accessors[s.input].count
            if c.target.path == "weights":
                assert node.mesh is not None and out.type == "SCALAR"
                assert out.count == n_in * n_targets[node.mesh], "weights: input count x targets"
            else:
                atype, k = per[c.target.path]
                assert out.type == atype and out.count == n_in * k
    return g


# --------------------------------------------------------------------- tests


def test_character3d_from_glb_morph_targets(tmp_path):
    v, f = head()
    d = displacements(v, M)
    d["+2"][::2] = 0.0  # a sparse target (Blender's default for shape keys) moves only some vertices
    write_head(tmp_path / "head.glb", v, f, d, sparse=("+2",))
    rc, out, err = run("character3d", tmp_path / "head.glb", "--model", MODEL, "-o", tmp_path / "c.json")
    assert rc == 0, err
    assert "morph targets from head.glb" in out
    c = mf.read_character(tmp_path / "c.json")
    assert c.dims == 3 and len(c.landmarks) == len(v)
    assert np.allclose(c.sketch("mean").landmarks, v, atol=1e-6)
    for k in range(1, M + 1):
        assert np.allclose(c.sketch(f"+{k}").landmarks, v + d[f"+{k}"], atol=1e-6)
        assert np.allclose(c.sketch(f"-{k}").landmarks, v + d[f"-{k}"], atol=1e-6)
    assert np.array_equal(c.mesh, f)


def test_character3d_gltf_json_two_primitives(tmp_path):
    """A .gltf (JSON + .bin) whose mesh has two primitives over the same
    vertices: merged, and the copies welded back to one vertex each."""
    v, f = head()
    d = displacements(v, M)
    write_head(tmp_path / "head.gltf", v, f, d, split=True)
    rc, out, err = run("character3d", tmp_path / "head.gltf", "--model", MODEL, "-o", tmp_path / "c.json")
    assert rc == 0, err
    c = mf.read_character(tmp_path / "c.json")
    assert np.allclose(c.sketch("mean").landmarks, v, atol=1e-6)
    assert np.allclose(c.sketch("-4").landmarks, v + d["-4"], atol=1e-6)
    assert np.array_equal(c.mesh, f)
    (tmp_path / "head.bin").unlink()
    rc, _, err = run("character3d", tmp_path / "head.gltf", "--model", MODEL, "-o", tmp_path / "c.json")
    assert rc == 2 and "head.bin not found" in err and len(err.strip().splitlines()) == 1


def test_character3d_glb_node_transform_and_slot_table(tmp_path):
    v, f = head()
    d = displacements(v, M)
    names = [f"key{i}" for i in range(len(d))] + ["blink"]
    targets = dict(zip(names, list(d.values()) + [np.ones_like(v)]))
    node = pygltflib.Node(name="Head", mesh=0, translation=[0.0, 1.5, 0.0])
    write_head(tmp_path / "head.glb", v, f, targets, node=node)
    table = dict(zip(names, d))
    (tmp_path / "slots.json").write_text(json.dumps(table))
    rc, out, err = run(
        "character3d",
        tmp_path / "head.glb",
        "--target-slots",
        tmp_path / "slots.json",
        "--model",
        MODEL,
        "-o",
        tmp_path / "c.json",
    )
    assert rc == 0, err
    assert "'blink'" in err and "ignored" in err
    c = mf.read_character(tmp_path / "c.json")
    up = v + [0.0, 1.5, 0.0]
    assert np.allclose(c.sketch("mean").landmarks, up, atol=1e-6)
    assert np.allclose(c.sketch("-3").landmarks, up + d["-3"], atol=1e-6)


def test_character3d_glb_errors(tmp_path):
    v, f = head()
    d = displacements(v, M)
    cases = []
    write_head(tmp_path / "none.glb", v, f, {})
    cases.append(("none.glb", "no morph targets"))
    bad = dict(d)
    bad["smile"] = bad.pop("+1")
    write_head(tmp_path / "name.glb", v, f, bad)
    cases.append(("name.glb", "'smile' is not a slot"))
    few = {k: x for k, x in d.items() if k not in ("+3", "-5")}
    write_head(tmp_path / "few.glb", v, f, few)
    cases.append(("few.glb", "missing +3, -5"))
    short = dict(d)
    short["-2"] = d["-2"][:-4]
    write_head(tmp_path / "count.glb", v, f, short)
    cases.append(("count.glb", "has 38 vertices, the base mesh has 42"))
    write_head(tmp_path / "unnamed.glb", v, f, d, names=[])
    cases.append(("unnamed.glb", "no names"))
    (tmp_path / "junk.glb").write_bytes(b"glTF not really")
    cases.append(("junk.glb", "cannot read the glTF file"))
    for name, want in cases:
        rc, out, err = run("character3d", tmp_path / name, "--model", MODEL, "-o", tmp_path / "c.json")
        assert rc == 2, (name, err)
        lines = err.strip().splitlines()
        assert len(lines) == 1 and name in lines[0] and want in lines[0], (name, err)
        assert "Traceback" not in err
    assert not (tmp_path / "c.json").exists()


def write_track(path, m, rows=8, lost=(4,)):
    model = mf.read_expression_model(MODEL)
    rng = np.random.default_rng(1)
    e = rng.normal(size=(rows, m)) * np.sqrt(model.eigenvalues) * 1.5
    e[0, 0] = 10.0  # clamped to 3 sigma
    success = np.ones(rows, dtype=bool)
    success[list(lost)] = False
    e[~success] = np.nan
    n = model.scheme.n
    pts = np.where(success[:, None, None], 100.0, np.nan) * np.ones((rows, n, 2))
    pose = np.column_stack(
        [np.full(rows, 150.0), np.full(rows, 150.0), np.linspace(50, 60, rows), np.linspace(0, 0.3, rows)]
    )
    pose[~success] = np.nan
    ts = np.arange(rows) / 30.0
    mf.write_track(
        path,
        mf.Track(model.scheme.name, n, m, np.arange(rows), ts, np.full(rows, 0.9), success, pts, e, pose),
    )
    return mf.read_track(path)


@pytest.mark.parametrize("asymmetric", [False, True])
def test_render_glb_animation(tmp_path, asymmetric):
    import trimesh

    v, f = head()
    write_head(tmp_path / "head.glb", v, f, displacements(v, M))
    assert run("character3d", tmp_path / "head.glb", "--model", MODEL, "-o", tmp_path / "c.json")[0] == 0
    c = mf.read_character(tmp_path / "c.json")
    if asymmetric:
        # an asymmetric imitation model from the same slots
        x0, xp, xm = (
            c.sketch("mean").landmarks,
            np.stack([c.sketch(f"+{k}").landmarks for k in range(1, M + 1)]),
            np.stack([c.sketch(f"-{k}").landmarks for k in range(1, M + 1)]),
        )
        from modeler._files import _mf_imitation
        from modeler.character import build_character

        c.imitation = _mf_imitation(build_character(x0, xp, xm, asymmetric=True))
        mf.write_character(tmp_path / "c.json", c)
    track = write_track(tmp_path / "t.csv", M)
    rc, out, err = run("render", tmp_path / "c.json", "--track", tmp_path / "t.csv", "-o", tmp_path / "anim.glb")
    assert rc == 0, err
    assert "8 frames at 30 fps" in out
    g = validate(tmp_path / "anim.glb")

    # A second, independent reader sees the same base mesh.
    scene = trimesh.load(str(tmp_path / "anim.glb"))
    geoms = list(scene.geometry.values()) if hasattr(scene, "geometry") else [scene]
    assert len(geoms) == 1
    assert np.allclose(geoms[0].vertices, c.imitation.mean, atol=1e-6)
    assert len(geoms[0].faces) == len(f)

    # The weights over time reproduce the imitation, frame by frame, at the track's rate.
    bufs = _buffers(g, tmp_path / "anim.glb")
    prim = g.meshes[0].primitives[0]
    base = _accessor(g, bufs, "a", prim.attributes.POSITION, "p")
    disp = np.stack([_accessor(g, bufs, "a", t["POSITION"], "t") for t in prim.targets])
    assert g.meshes[0].extras["targetNames"] == [f"{s}{k}" for k in range(1, M + 1) for s in "+-"]
    an = g.animations[0]
    by_path = {ch.target.path: an.samplers[ch.sampler] for ch in an.channels}
    times = _accessor(g, bufs, "a", by_path["weights"].input, "in")[:, 0]
    assert np.allclose(times, np.arange(8) / 30.0, atol=1e-6)
    w = _accessor(g, bufs, "a", by_path["weights"].output, "w")[:, 0].reshape(8, -1)
    assert w.min() >= 0 and w.max() <= 1 + 1e-6
    want, _ = track_shapes(c, track.e, track.success)
    got = base[None] + np.tensordot(w, disp, axes=1)
    assert np.abs(got - want).max() < 1e-5
    # The head's roll (clockwise on screen = about -z, y up) and scale.
    roll, scale = pose_transforms(track.pose, ~track.success)
    q = _accessor(g, bufs, "a", by_path["rotation"].output, "r")
    assert np.allclose(q[:, 3], np.cos(roll / 2), atol=1e-6) and np.allclose(q[:, 2], -np.sin(roll / 2), atol=1e-6)
    s = _accessor(g, bufs, "a", by_path["scale"].output, "s")
    assert np.allclose(s, scale[:, None], atol=1e-6)

    # The written head reads back as a character: same mean, same slots.
    rc, _, err = run("character3d", tmp_path / "anim.glb", "--model", MODEL, "-o", tmp_path / "again.json")
    assert rc == 0, err
    again = mf.read_character(tmp_path / "again.json")
    assert np.allclose(again.sketch("mean").landmarks, c.imitation.mean, atol=1e-6)


def test_render_glb_errors(tmp_path):
    v, f = head()
    write_head(tmp_path / "head.glb", v, f, displacements(v, M))
    assert run("character3d", tmp_path / "head.glb", "--model", MODEL, "-o", tmp_path / "c.json")[0] == 0
    write_track(tmp_path / "t.csv", M)
    rc, _, err = run("render", tmp_path / "c.json", "--track", tmp_path / "t.csv", "-o", tmp_path / "a.gltf")
    assert rc == 2 and "ending in .glb" in err
    rc, _, err = run("render", tmp_path / "c.json", "--track", tmp_path / "t.csv", "-o", tmp_path / "no" / "a.glb")
    assert rc == 2 and "does not exist" in err
    two_d = ROOT / "assets" / "default" / "character.json"
    if mf.read_character(two_d).model.m == M:
        rc, _, err = run("render", two_d, "--track", tmp_path / "t.csv", "-o", tmp_path / "a.glb")
        assert rc == 2 and "2D" in err
