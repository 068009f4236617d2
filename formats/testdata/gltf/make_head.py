"""Writes head.glb, the tiny glTF head of the Rust reader's tests, and (run from
the repository root) head.json: what `modeler character3d head.glb` makes of it.

    .venv/bin/python formats/testdata/gltf/make_head.py

A 6×6 grid bent into a shell, in two primitives that share one row (split at a
"seam": the modeler and the Rust reader weld it back to 36 vertices), 20 morph
targets named by slot (+1, -1, … +10, -10; m = the default model's 10) in a
shuffled order, the last one as a sparse accessor, under a parent node with a
rotation, scale and translation (values exact in float32).
"""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pygltflib

from modeler.gltf import _Blob  # the modeler's glTF buffer writer (accessors and views in order)

HERE = Path(__file__).parent
M = 10


def f32(x):
    return np.asarray(x, dtype=np.float32).astype(np.float64)


def main():
    rng = np.random.default_rng(13)
    u, v = np.meshgrid(np.linspace(-1, 1, 6), np.linspace(-1, 1, 6))
    grid = np.column_stack(
        [0.08 * u.ravel(), 0.1 * v.ravel(), 0.05 * (1 - u.ravel() ** 2) * (1 - 0.3 * v.ravel() ** 2)]
    )
    names = [f"{s}{k}" for k in range(1, M + 1) for s in "+-"]
    order = rng.permutation(len(names))
    names = [names[i] for i in order]
    disp = rng.normal(scale=0.004, size=(len(names), 36, 3))
    disp[:, :, 2] *= 0.5
    # Two primitives: rows 0-2 and rows 2-5 (row 2 in both: the seam).
    rows = [np.arange(0, 18), np.arange(12, 36)]

    def tris(nr):
        out = []
        for r in range(nr - 1):
            for c in range(5):
                a = r * 6 + c
                out += [[a, a + 1, a + 6], [a + 1, a + 7, a + 6]]
        return np.array(out, dtype=np.uint32)

    g = pygltflib.GLTF2(asset=pygltflib.Asset(version="2.0", generator="mimic formats/testdata/gltf/make_head.py"))
    blob = _Blob(g)

    def add(arr, ctype, atype):
        # Every float VEC3 accessor with its min and max.
        return blob.add(arr, ctype, atype, bounds=ctype == 5126 and atype == "VEC3")

    prims = []
    for r in rows:
        pos = add(grid[r], 5126, "VEC3")
        idx = add(tris(len(r) // 6).ravel(), 5125, "SCALAR")
        targets = []
        for ti in range(len(names)):
            d = disp[ti, r]
            if ti == len(names) - 1:
                # A sparse accessor: a zero base, the moved vertices given.
                moved = np.arange(0, len(r), 2)
                d = np.zeros_like(d)
                d[moved] = disp[ti, r][moved]
                i_acc = add(moved, 5125, "SCALAR")
                v_acc = add(d[moved], 5126, "VEC3")
                g.accessors.append(
                    pygltflib.Accessor(
                        componentType=5126,
                        count=len(r),
                        type="VEC3",
                        sparse=pygltflib.Sparse(
                            count=len(moved),
                            indices=pygltflib.AccessorSparseIndices(
                                bufferView=g.accessors[i_acc].bufferView, componentType=5125
                            ),
                            values=pygltflib.AccessorSparseValues(bufferView=g.accessors[v_acc].bufferView),
                        ),
                    )
                )
                targets.append({"POSITION": len(g.accessors) - 1})
            else:
                targets.append({"POSITION": add(d, 5126, "VEC3")})
        prims.append(
            pygltflib.Primitive(attributes=pygltflib.Attributes(POSITION=pos), indices=idx, mode=4, targets=targets)
        )
    g.meshes.append(pygltflib.Mesh(name="tiny", primitives=prims, extras={"targetNames": names}))
    angle = 0.3
    rot = f32([0.0, np.sin(angle / 2) * 0.6, np.sin(angle / 2) * 0.8, np.cos(angle / 2)])
    g.nodes.append(pygltflib.Node(name="head", translation=[0.0, 1.5, 0.25], scale=[1.25, 1.25, 1.25], children=[1]))
    g.nodes.append(pygltflib.Node(name="mesh", mesh=0, rotation=[float(x) for x in rot]))
    g.scenes.append(pygltflib.Scene(nodes=[0]))
    g.scene = 0
    g.buffers.append(pygltflib.Buffer(byteLength=len(blob.data)))
    g.set_binary_blob(bytes(blob.data))
    out = HERE / "head.glb"
    g.save_binary(str(out))
    subprocess.run(
        [
            str(Path(sys.executable).parent / "modeler"),
            "character3d",
            str(out),
            "--model",
            "assets/default/model.npz",
            "-o",
            str(HERE / "head.json"),
        ],
        check=True,
    )


if __name__ == "__main__":
    main()
