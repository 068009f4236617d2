"""Draws the mean sketches of the two default characters, from the default model.

Usage: python scripts/defaults/design_characters.py MODEL.npz OUT_DIR

Writes OUT_DIR/boy_mean.json and OUT_DIR/cat_mean.json (mimic.character files
holding only the ``mean`` sketch, m = 0) and OUT_DIR/cat_correspondence.json.
``modeler prefill`` then makes their 2m ±3σ sketches; see scripts/make_defaults.

The boy is a line-sketch face in the spirit of the paper's (its own design):
the 38 face points (named like the face's, so prefill pairs them by name) plus
hair, ears, pupils, forehead and neck. The cat shares no structure with the
face: its own landmarks, tied to the face by a short correspondence list.
"""

import sys
from pathlib import Path

import mimic_formats as mf
import numpy as np

CANVAS = (400.0, 480.0)
SKIN, HAIR, INK = "#f4d3ae", "#4b2e1a", "#2b2118"


def face_points(model):
    """The model's mean, in canvas pixels, by point name."""
    mean = np.asarray(model.mean, float)
    names = [p.name for p in model.scheme.points]
    eye = np.linalg.norm(mean[names.index("eye_l_outer")] - mean[names.index("eye_r_outer")])
    scale = 125.0 / eye  # 125 px between the outer eye corners
    centre = np.array([CANVAS[0] / 2, CANVAS[1] * 0.56])
    pts = (mean - mean.mean(axis=0)) * scale + centre
    return names, {n: pts[i] for i, n in enumerate(names)}, scale / (1.0 / eye)


def character(name, landmarks, strokes):
    names = [n for n, _ in landmarks]
    xy = np.array([p for _, p in landmarks], float)
    index = {n: i for i, n in enumerate(names)}
    out = []
    for s in strokes:
        out.append(
            mf.Stroke(
                points=[index[n] for n in s["points"]],
                closed=s.get("closed", False),
                width=s.get("width", 3.0),
                color=s.get("color", INK),
                fill=s.get("fill"),
            )
        )
    return mf.Character(
        name=name,
        dims=2,
        canvas=CANVAS,
        model=mf.ModelRef(path="model.npz", m=0, scheme="paper38", eigenvalues=[]),
        landmarks=names,
        strokes=out,
        sketches=[mf.Sketch(slot="mean", landmarks=xy)],
        mesh=None,
        imitation=None,
    )


def line_names(scheme):
    """The scheme's lines (the polylines its points are drawn along) by point name."""
    return [[scheme.points[i].name for i in line.points] for line in scheme.lines]


def boy(names, p, lines):
    """The boy: the 38 face points (under their own names, so that prefill
    pairs them with the face's) and the parts the face model has no points for,
    placed relative to them in units of the outer-eye distance so that they
    scale with the face; his face drawn along the scheme's `lines`."""
    eye = np.linalg.norm(p["eye_l_outer"] - p["eye_r_outer"])
    lm = [(n, p[n]) for n in names]
    # The landmark order is the file's, which the strokes index: keep it.
    lm += boy_head_top(names, p, eye) + boy_ears(p, eye) + boy_pupils(p, eye) + boy_neck(p, eye)
    return character("boy", lm, boy_strokes(lines))


def boy_head_top(names, p, eye):
    """Forehead, hair and fringe: arcs over the brows, between the temples
    (the top contour points), which the face's points do not reach."""
    brow_y = min(p[n][1] for n in names if n.startswith("brow"))
    cx = (p["contour_r1"][0] + p["contour_l1"][0]) / 2
    half = (p["contour_l1"][0] - p["contour_r1"][0]) / 2
    # Forehead: an arc from temple to temple over the brows.
    forehead = []
    for k, t in enumerate(np.linspace(np.pi * 0.95, np.pi * 0.05, 7)):
        forehead.append(
            (f"forehead_{k}", np.array([cx + half * 1.02 * np.cos(t), brow_y - 0.25 * eye - 0.75 * eye * np.sin(t)]))
        )
    # Hair: a cap over the forehead, with a fringe.
    hair = []
    for k, t in enumerate(np.linspace(np.pi * 1.02, -0.02, 9)):
        hair.append(
            (f"hair_{k}", np.array([cx + half * 1.12 * np.cos(t), brow_y - 0.2 * eye - 0.95 * eye * np.sin(t)]))
        )
    fringe = [
        (f"fringe_{k}", np.array([cx + half * x, brow_y - 0.18 * eye + 0.08 * eye * np.sin(k * 1.7)]))
        for k, x in enumerate(np.linspace(0.9, -0.9, 6))
    ]
    return forehead + hair + fringe


def boy_ears(p, eye):
    """Ears beside the upper contour, four points each."""
    ears = []
    for side, sign, top in (("r", -1, "contour_r1"), ("l", 1, "contour_l1")):
        a = p[top]
        ears += [
            (f"ear_{side}_0", a + np.array([0.0, -0.12 * eye])),
            (f"ear_{side}_1", a + np.array([sign * 0.22 * eye, -0.05 * eye])),
            (f"ear_{side}_2", a + np.array([sign * 0.18 * eye, 0.28 * eye])),
            (f"ear_{side}_3", a + np.array([0.0, 0.33 * eye])),
        ]
    return ears


def boy_pupils(p, eye):
    """Irises: small closed curves of six points around the pupil points (a
    pupil is one point on the face; drawn, it needs an outline)."""
    pupils = []
    for side in "rl":
        c = p[f"pupil_{side}"]
        r = 0.065 * eye
        pupils += [
            (f"iris_{side}_{k}", c + r * np.array([np.cos(t), np.sin(t)]))
            for k, t in enumerate(np.linspace(0, 2 * np.pi, 6, endpoint=False))
        ]
    return pupils


def boy_neck(p, eye):
    """The neck's two sides, below the jaw."""
    return [
        ("neck_r_0", p["contour_r3"] + np.array([0.12 * eye, 0.1 * eye])),
        ("neck_r_1", p["contour_r3"] + np.array([0.16 * eye, 0.75 * eye])),
        ("neck_l_0", p["contour_l3"] + np.array([-0.12 * eye, 0.1 * eye])),
        ("neck_l_1", p["contour_l3"] + np.array([-0.16 * eye, 0.75 * eye])),
    ]


def boy_strokes(lines):
    """The boy's strokes by landmark name, drawn in this order: what is behind
    (neck, ears) first, so that the filled face and hair cover their ends. The
    face's parts follow paper38's lines (by name): contour, brows, eyes, nose, lips."""
    contour, brow_r, brow_l, eye_r, eye_l, bridge, nostrils, lips, mouth = lines
    strokes = [
        {"points": ["neck_r_0", "neck_r_1"], "width": 3},
        {"points": ["neck_l_0", "neck_l_1"], "width": 3},
        {"points": [f"ear_r_{k}" for k in range(4)], "closed": True, "fill": SKIN, "width": 3},
        {"points": [f"ear_l_{k}" for k in range(4)], "closed": True, "fill": SKIN, "width": 3},
        {
            "points": contour + [f"forehead_{k}" for k in range(6, -1, -1)][1:-1],
            "closed": True,
            "fill": SKIN,
            "width": 3.5,
        },
        {
            "points": [f"hair_{k}" for k in range(9)] + [f"fringe_{k}" for k in range(6)],
            "closed": True,
            "fill": HAIR,
            "color": HAIR,
            "width": 2,
        },
        {"points": eye_r, "closed": True, "fill": "#ffffff", "width": 2.5},
        {"points": eye_l, "closed": True, "fill": "#ffffff", "width": 2.5},
        *(
            {
                "points": [f"iris_{side}_{k}" for k in range(6)],
                "closed": True,
                "fill": "#3b2a20",
                "color": "#3b2a20",
                "width": 1,
            }
            for side in "rl"
        ),
        {"points": brow_r, "width": 7, "color": HAIR},
        {"points": brow_l, "width": 7, "color": HAIR},
        {"points": bridge, "width": 2.5},
        {"points": nostrils, "width": 2.5},
        {"points": lips, "closed": True, "fill": "#c8553d", "width": 2.5},
        {"points": mouth, "closed": True, "fill": "#5a1a14", "width": 1.5},
    ]
    return strokes


def cat(p):
    """A cat's head: landmarks of its own; only a few are tied to the face."""
    eye = 0.85 * np.linalg.norm(p["eye_l_outer"] - p["eye_r_outer"])
    c = (p["pupil_r"] + p["pupil_l"]) / 2 + np.array([0.0, 0.35 * eye])
    lm = []
    for k, t in enumerate(np.linspace(0, 2 * np.pi, 12, endpoint=False)):
        lm.append((f"head_{k}", c + np.array([1.15 * eye * np.cos(t), 0.95 * eye * np.sin(t)])))
    for side, sign in (("r", -1), ("l", 1)):
        base = c + np.array([sign * 0.75 * eye, -0.6 * eye])
        lm += [
            (f"ear_{side}_a", base + np.array([-sign * 0.35 * eye, -0.05 * eye])),
            (f"ear_{side}_tip", base + np.array([sign * 0.15 * eye, -0.75 * eye])),
            (f"ear_{side}_b", base + np.array([sign * 0.35 * eye, 0.2 * eye])),
        ]
    for side in "rl":
        e = p[f"pupil_{side}"]
        lm += [
            (f"eye_{side}_{k}", e + np.array([0.22 * eye * np.cos(t), 0.16 * eye * np.sin(t)]))
            for k, t in enumerate(np.linspace(0, 2 * np.pi, 4, endpoint=False))
        ]
        lm += [
            (f"slit_{side}_top", e + np.array([0.0, -0.12 * eye])),
            (f"slit_{side}_bottom", e + np.array([0.0, 0.12 * eye])),
        ]
    nose = p["nose_tip"] + np.array([0.0, 0.05 * eye])
    lm += [
        ("nose_l", nose + np.array([0.1 * eye, -0.05 * eye])),
        ("nose_r", nose + np.array([-0.1 * eye, -0.05 * eye])),
        ("nose_tip", nose + np.array([0.0, 0.07 * eye])),
    ]
    lm += [
        ("mouth_r", p["mouth_r_corner"]),
        ("mouth_mid", p["lip_lower_mid"]),
        ("mouth_l", p["mouth_l_corner"]),
        ("chin", p["chin"] - np.array([0.0, 0.3 * eye])),
    ]
    for side, sign in (("r", -1), ("l", 1)):
        root = nose + np.array([sign * 0.3 * eye, 0.15 * eye])
        for k, dy in enumerate((-0.12, 0.05, 0.22)):
            lm += [
                (f"whisker_{side}{k}_0", root + np.array([0.0, dy * eye])),
                (f"whisker_{side}{k}_1", root + np.array([sign * 0.9 * eye, (dy * 1.8 - 0.05) * eye])),
            ]
    strokes = [
        {"points": ["ear_r_a", "ear_r_tip", "ear_r_b"], "closed": True, "fill": "#d9822b", "width": 3},
        {"points": ["ear_l_a", "ear_l_tip", "ear_l_b"], "closed": True, "fill": "#d9822b", "width": 3},
        {"points": [f"head_{k}" for k in range(12)], "closed": True, "fill": "#f0a04b", "width": 3.5},
        {"points": [f"eye_r_{k}" for k in range(4)], "closed": True, "fill": "#c8e64c", "width": 2.5},
        {"points": [f"eye_l_{k}" for k in range(4)], "closed": True, "fill": "#c8e64c", "width": 2.5},
        {"points": ["slit_r_top", "slit_r_bottom"], "width": 4},
        {"points": ["slit_l_top", "slit_l_bottom"], "width": 4},
        {"points": ["nose_r", "nose_l", "nose_tip"], "closed": True, "fill": "#e0707a", "width": 2},
        {"points": ["mouth_r", "mouth_mid", "mouth_l"], "width": 3},
        {"points": ["nose_tip", "mouth_mid"], "width": 2.5},
    ] + [{"points": [f"whisker_{s}{k}_0", f"whisker_{s}{k}_1"], "width": 1.5} for s in "rl" for k in range(3)]
    corr = {
        "format": "mimic.correspondence",
        "version": 1,
        "pairs": [
            ["eye_r_0", "eye_r_inner"],
            ["eye_r_2", "eye_r_outer"],
            ["eye_l_0", "eye_l_outer"],
            ["eye_l_2", "eye_l_inner"],
            ["slit_r_top", "eye_r_upper"],
            ["slit_r_bottom", "eye_r_lower"],
            ["slit_l_top", "eye_l_upper"],
            ["slit_l_bottom", "eye_l_lower"],
            ["ear_r_tip", "brow_r_mid"],
            ["ear_l_tip", "brow_l_mid"],
            ["nose_tip", "nose_tip"],
            ["mouth_r", "mouth_r_corner"],
            ["mouth_l", "mouth_l_corner"],
            ["mouth_mid", "lip_lower_mid"],
            ["head_3", "chin"],
            ["head_0", "contour_l2"],
            ["head_6", "contour_r2"],
        ],
    }
    return character("cat", lm, strokes), corr


def main(model_path, out_dir):
    import json

    model = mf.read_expression_model(model_path)
    names, p, _ = face_points(model)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    mf.write_character(out / "boy_mean.json", boy(names, p, line_names(model.scheme)))
    c, corr = cat(p)
    mf.write_character(out / "cat_mean.json", c)
    (out / "cat_correspondence.json").write_text(json.dumps(corr, indent=1) + "\n")
    print(f"wrote {out / 'boy_mean.json'}, {out / 'cat_mean.json'}, {out / 'cat_correspondence.json'}")


if __name__ == "__main__":
    main(*sys.argv[1:3])
