"""Designs the default 3D character's head: a mesh the script generates (no
downloaded model), and which of its vertices stand for the face's points.

The head is an ellipsoid whose front carries the face: the expression model's
mean face is laid onto it, and the features are shaped there (a nose ridge, eye
sockets, a mouth groove, brow ridges), so that the pre-fill of `modeler
character3d` moves the geometry the face's points move. Axes as every 3D
character: y up, z towards the viewer (formats/SPEC.md, "character").

Usage: design_head.py MODEL.npz OUT_DIR  ->  OUT_DIR/head.obj,
OUT_DIR/head_correspondence.json (pairs `v<index>` -> face point); see
scripts/make_defaults.
"""

import json
import sys
from pathlib import Path

import mimic_formats as mf
import numpy as np
import trimesh

#: The head's half-axes (x across, y up, z front), in the mesh's own units.
RADII = np.array([0.8, 1.05, 0.9])


def face_on_head(mean):
    """The mean face's points (model frame, y down) placed on the head's front:
    (x, y) in the head's units (y up), the face spanning most of its width."""
    pts = np.asarray(mean, dtype=np.float64).copy()
    pts[:, 1] = -pts[:, 1]
    width = np.ptp(pts[:, 0])
    pts = pts * (1.4 * RADII[0] / width)
    # Brows a little above the equator, the chin near the bottom of the front.
    top, bottom = pts[:, 1].max(), pts[:, 1].min()
    return pts + np.array([0.0, 0.3 - top + (top - bottom) * 0.05])


def segment_distance(p, a, b):
    """Distance of the points p (n, 2) from the segment a-b."""
    ab = b - a
    t = np.clip(((p - a) @ ab) / max(float(ab @ ab), 1e-12), 0.0, 1.0)
    return np.linalg.norm(p - (a + t[:, None] * ab), axis=1)


def shaped_head(face, names):
    """The ellipsoid with the features pressed into (or raised from) its front."""
    mesh = trimesh.creation.icosphere(subdivisions=3, radius=1.0)
    v = np.asarray(mesh.vertices) * RADII
    at = {n: face[i] for i, n in enumerate(names)}
    xy, front = v[:, :2], np.clip(v[:, 2] / RADII[2], 0.0, 1.0)

    def bump(dist, sigma, height):
        return height * np.exp(-0.5 * (dist / sigma) ** 2)

    d = bump(segment_distance(xy, at["nose_bridge"], at["nose_tip"]), 0.1, 0.2)
    d += bump(np.linalg.norm(xy - at["nose_tip"], axis=1), 0.06, 0.06)
    for eye in ("pupil_r", "pupil_l"):
        d -= bump(np.linalg.norm(xy - at[eye], axis=1), 0.13, 0.16)
    d -= bump(segment_distance(xy, at["mouth_r_corner"], at["mouth_l_corner"]), 0.05, 0.09)
    for a, b in (("brow_r_outer", "brow_r_inner"), ("brow_l_inner", "brow_l_outer")):
        d += bump(segment_distance(xy, at[a], at[b]), 0.06, 0.07)
    # Only the front carries the face; the back of the head stays smooth.
    v[:, 2] += d * front**2
    return trimesh.Trimesh(vertices=v, faces=mesh.faces, process=False)


def correspondence(mesh, face, names):
    """Each face point tied to the front vertex nearest to it (each vertex once)."""
    v = np.asarray(mesh.vertices)
    front = np.flatnonzero(v[:, 2] > 0.2)
    used, pairs = set(), []
    for i, n in enumerate(names):
        order = front[np.argsort(np.linalg.norm(v[front, :2] - face[i], axis=1))]
        k = next(int(j) for j in order if int(j) not in used)
        used.add(k)
        pairs.append([f"v{k}", n])
    return {"format": "mimic.correspondence", "version": 1, "pairs": pairs}


def main(argv):
    if len(argv) != 3:
        sys.exit("usage: design_head.py MODEL.npz OUT_DIR")
    model = mf.read_expression_model(argv[1])
    names = [p.name for p in model.scheme.points]
    out = Path(argv[2])
    out.mkdir(parents=True, exist_ok=True)
    face = face_on_head(model.mean)
    mesh = shaped_head(face, names)
    mesh.export(out / "head.obj")
    (out / "head_correspondence.json").write_text(json.dumps(correspondence(mesh, face, names), indent=1) + "\n")


if __name__ == "__main__":
    main(sys.argv)
