"""SVG sketches: import-svg, export-svg, prefill with SVG (formats/SPEC.md, "SVG sketches")."""

import io
import shutil
from pathlib import Path

import mimic_formats as mf
import numpy as np
import pytest

from modeler.cli import main

ROOT = Path(__file__).resolve().parents[2]
BOY = ROOT / "assets" / "default" / "boy.json"
MODEL = ROOT / "assets" / "default" / "model.npz"


def run(*argv):
    out, err = io.StringIO(), io.StringIO()
    rc = main([str(a) for a in argv], out=out, err=err)
    return rc, out.getvalue(), err.getvalue()


# As Inkscape 1.x writes a file: namedview, layers (the ± ones hidden, one
# moved so it carries a transform), a group with its own transform, relative
# commands, cubic segments, ids of a duplicated layer with Inkscape's -N suffix,
# styles with opacities. No mimic attributes: a drawing made from scratch.
INKSCAPE = """<?xml version="1.0" encoding="UTF-8" standalone="no"?>
<!-- Created with Inkscape (http://www.inkscape.org/) -->
<svg
   width="200"
   height="100"
   viewBox="0 0 200 100"
   version="1.1"
   id="svg5"
   inkscape:version="1.2.2 (b0a8486541, 2022-12-01)"
   sodipodi:docname="face.svg"
   xmlns:inkscape="http://www.inkscape.org/namespaces/inkscape"
   xmlns:sodipodi="http://sodipodi.sourceforge.net/DTD/sodipodi-0.dtd"
   xmlns="http://www.w3.org/2000/svg"
   xmlns:svg="http://www.w3.org/2000/svg">
  <sodipodi:namedview
     id="namedview7"
     pagecolor="#ffffff"
     inkscape:document-units="px"
     inkscape:current-layer="layer1" />
  <defs
     id="defs2" />
  <g
     inkscape:label="mean"
     inkscape:groupmode="layer"
     id="layer1">
    <path
       style="fill:#c8553d;fill-opacity:1;stroke:#2b2118;stroke-width:2.5;stroke-linecap:round;stroke-linejoin:round;stroke-opacity:1"
       d="m 100,60 c 10,-10 40,-10 50,0 l -25,20 z"
       id="mouth" />
    <g
       id="g840"
       transform="translate(10,5)">
      <path
         style="fill:none;stroke:#4b2e1a;stroke-width:4;stroke-opacity:0.5"
         d="M 20,20 C 30,10 40,10 50,20 60,30 70,30 80,20"
         id="brow" />
    </g>
  </g>
  <g
     inkscape:groupmode="layer"
     id="layer2"
     inkscape:label="+1"
     style="display:none"
     transform="translate(0,-10)">
    <path
       style="fill:#c8553d;fill-opacity:1;stroke:#2b2118;stroke-width:2.5;stroke-linecap:round;stroke-linejoin:round;stroke-opacity:1"
       d="m 100,60 c 10,-20 40,-20 50,0 l -25,30 z"
       id="mouth-3" />
    <g
       id="g840-6"
       transform="translate(10,5)">
      <path
         style="fill:none;stroke:#4b2e1a;stroke-width:4;stroke-opacity:0.5"
         d="m 20,20 c 10,-10 20,-10 30,0 10,10 20,10 30,0"
         id="brow-1" />
    </g>
  </g>
  <g
     inkscape:groupmode="layer"
     id="layer3"
     inkscape:label="-1"
     style="display:none">
    <path
       style="fill:#c8553d;stroke:#2b2118;stroke-width:2.5"
       d="M 100,60 L 150,60 L 125,70 Z"
       id="mouth-5" />
    <path
       style="fill:none;stroke:#4b2e1a;stroke-width:4;stroke-opacity:0.5"
       transform="scale(2)"
       d="M 15,12.5 h 15 h 15"
       id="brow-2" />
  </g>
</svg>
"""

M1 = mf.ModelRef("model.npz", 1, "paper38", np.ones(1))


def test_inkscape_layers_transforms_relative_cubic(tmp_path):
    f = tmp_path / "face.svg"
    f.write_text(INKSCAPE)
    c, copied = mf.read_character_svg(f, M1)
    assert copied == []
    assert c.canvas == (200.0, 100.0)
    assert c.landmarks == ["mouth_0", "mouth_1", "mouth_2", "brow_0", "brow_1", "brow_2"]
    mouth, brow = c.strokes
    assert (mouth.points, mouth.closed, mouth.width, mouth.color, mouth.fill) == (
        [0, 1, 2],
        True,
        2.5,
        "#2b2118",
        "#c8553d",
    )
    assert (brow.points, brow.closed, brow.width, brow.color, brow.fill) == ([3, 4, 5], False, 4.0, "#4b2e1a80", None)
    mean = c.sketch("mean").landmarks
    np.testing.assert_allclose(mean, [[100, 60], [150, 60], [125, 80], [30, 25], [60, 25], [90, 25]])
    # +1: the layer's translate(0,-10), the group's translate(10,5), relative cubics.
    np.testing.assert_allclose(
        c.sketch("+1").landmarks, [[100, 50], [150, 50], [125, 80], [30, 15], [60, 15], [90, 15]]
    )
    # -1: absolute lines, a path scaled by 2 (h commands).
    np.testing.assert_allclose(
        c.sketch("-1").landmarks, [[100, 60], [150, 60], [125, 70], [30, 25], [60, 25], [90, 25]]
    )


def test_inkscape_file_through_the_cli(tmp_path):
    f = tmp_path / "face.svg"
    f.write_text(INKSCAPE)
    rc, out, err = run("import-svg", f, "--model", MODEL, "-o", tmp_path / "face.json")
    assert rc == 0, err
    c = mf.read_character(tmp_path / "face.json")
    assert c.model.m == 10 and len(c.sketches) == 21
    assert "+2" in err and "copies of the mean" in err
    np.testing.assert_allclose(c.sketch("+2").landmarks, c.sketch("mean").landmarks)
    assert c.sketch("+2").edited is False


@pytest.mark.parametrize("layered", [False, True])
def test_round_trip_boy(tmp_path, layered):
    target = tmp_path / ("boy.svg" if layered else "boy")
    rc, out, err = run("export-svg", BOY, "-o", target)
    assert rc == 0, err
    if not layered:
        assert sorted(p.name for p in target.iterdir()) == sorted(f"{s}.svg" for s in mf.slot_names(10))
    rc, out, err = run("import-svg", target, "--model", MODEL, "-o", tmp_path / "back.json")
    assert rc == 0, err
    a, b = mf.read_character(BOY), mf.read_character(tmp_path / "back.json")
    assert b.landmarks == a.landmarks
    assert b.name == a.name and b.canvas == a.canvas
    for sa, sb in zip(a.strokes, b.strokes, strict=True):
        assert (sa.points, sa.closed, sa.width, sa.color.lower(), sa.fill and sa.fill.lower()) == (
            sb.points,
            sb.closed,
            sb.width,
            sb.color,
            sb.fill,
        )
    for s in a.sketches:
        np.testing.assert_allclose(b.sketch(s.slot).landmarks, s.landmarks, atol=1e-3, rtol=0)
        assert b.sketch(s.slot).background == s.background
    rc, _, err = run("character", tmp_path / "back.json", "--model", MODEL, "-o", tmp_path / "built.json")
    assert rc == 0, err


def one_line_error(rc, out, err, *words):
    assert rc == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("modeler: error: "), err
    assert "Traceback" not in err
    for w in words:
        assert w in lines[0], (w, lines[0])


def test_slot_lacking_a_path_is_refused(tmp_path):
    d = tmp_path / "boy"
    assert run("export-svg", BOY, "-o", d)[0] == 0
    f = d / "+1.svg"
    text = f.read_text()
    start = text.index('<path id="mouth"')
    f.write_text(text[:start] + text[text.index("/>", start) + 2 :])
    one_line_error(*run("import-svg", d, "--model", MODEL, "-o", tmp_path / "x.json"), str(f), "mouth", "+1", "missing")
    assert not (tmp_path / "x.json").exists()


def test_node_count_and_extra_path_refused(tmp_path):
    f = tmp_path / "face.svg"
    # a node fewer in -1's brow
    f.write_text(INKSCAPE.replace('d="M 15,12.5 h 15 h 15"', 'd="M 15,12.5 h 30"'))
    one_line_error(*run("import-svg", f, "--model", MODEL, "-o", tmp_path / "x.json"), str(f), "brow", "-1", "3 nodes")
    # a path the mean lacks in +1
    extra = '<path style="stroke:#000000;stroke-width:1" d="M 0,0 L 5,5" id="stray" />\n  </g>\n  <g\n     inkscape:groupmode="layer"\n     id="layer3"'
    f.write_text(INKSCAPE.replace('</g>\n  <g\n     inkscape:groupmode="layer"\n     id="layer3"', extra, 1))
    one_line_error(*run("import-svg", f, "--model", MODEL, "-o", tmp_path / "x.json"), str(f), "stray", "+1")


def test_other_errors_are_one_line(tmp_path):
    f = tmp_path / "face.svg"
    f.write_text(INKSCAPE.replace('d="m 100,60 c 10,-10 40,-10 50,0 l -25,20 z"', 'd="m 100,60 l 5,5 m 10,10 l 5,5"'))
    one_line_error(*run("import-svg", f, "--model", MODEL, "-o", tmp_path / "x.json"), str(f), "mouth", "subpath")
    f.write_text("<svg")
    one_line_error(*run("import-svg", f, "--model", MODEL, "-o", tmp_path / "x.json"), str(f))
    one_line_error(*run("import-svg", tmp_path / "nothing", "--model", MODEL, "-o", tmp_path / "x.json"), "nothing")
    empty = tmp_path / "empty"
    empty.mkdir()
    one_line_error(*run("import-svg", empty, "--model", MODEL, "-o", tmp_path / "x.json"), str(empty))


def test_shared_landmarks_must_coincide(tmp_path):
    d = tmp_path / "boy"
    assert run("export-svg", BOY, "-o", d)[0] == 0
    f = d / "mean.svg"
    text = f.read_text()
    # the nose ends at nose_base, where the nostrils' stroke passes too: move it
    start = text.index('<path id="nose"')
    end = text.index('"', text.index(' d="', start) + 4)
    last = text.rindex(" ", start, end)
    f.write_text(text[: last + 1] + "1,1" + text[end:])
    one_line_error(
        *run("import-svg", d, "--model", MODEL, "-o", tmp_path / "x.json"), str(f), "nose_base", "nostril", "mean"
    )


def test_prefill_from_svg_to_svg(tmp_path):
    d = tmp_path / "boy"
    assert run("export-svg", BOY, "-o", d)[0] == 0
    src = tmp_path / "drawn"
    src.mkdir()
    shutil.copy(d / "mean.svg", src / "mean.svg")
    rc, out, err = run("prefill", src / "mean.svg", "--model", MODEL, "-o", str(tmp_path / "filled") + "/")
    assert rc == 0, err
    assert sorted(p.name for p in (tmp_path / "filled").iterdir()) == sorted(f"{s}.svg" for s in mf.slot_names(10))
    assert str(tmp_path / "filled") in out and ".prefill-svg" not in out
    assert not list(tmp_path.glob(".prefill-svg*"))
    rc, out, err = run("prefill", src / "mean.svg", "--model", MODEL, "-o", tmp_path / "filled.json")
    assert rc == 0, err
    rc, _, err = run("import-svg", tmp_path / "filled", "--model", MODEL, "-o", tmp_path / "back.json")
    assert rc == 0, err
    want, got = mf.read_character(tmp_path / "filled.json"), mf.read_character(tmp_path / "back.json")
    for s in want.sketches:
        np.testing.assert_allclose(got.sketch(s.slot).landmarks, s.landmarks, atol=1e-3, rtol=0)
    # one layered file out
    rc, _, err = run("prefill", BOY, "--model", MODEL, "-o", tmp_path / "all.svg", "--replace-edited")
    assert rc == 0, err
    c, copied = mf.read_character_svg(tmp_path / "all.svg", want.model)
    assert copied == [] and len(c.sketches) == 21


def test_hidden_layer_in_a_slot_file_counts(tmp_path):
    d = tmp_path / "boy"
    assert run("export-svg", BOY, "-o", d)[0] == 0
    f = d / "+1.svg"
    f.write_text(f.read_text().replace('inkscape:label="+1"', 'inkscape:label="+1" style="display:none"'))
    rc, _, err = run("import-svg", d, "--model", MODEL, "-o", tmp_path / "back.json")
    assert rc == 0, err
    np.testing.assert_allclose(
        mf.read_character(tmp_path / "back.json").sketch("+1").landmarks,
        mf.read_character(BOY).sketch("+1").landmarks,
        atol=1e-3,
        rtol=0,
    )


def test_background_drawn_under_the_strokes_and_kept(tmp_path):
    import cv2

    work = tmp_path / "char"
    work.mkdir()
    img = np.full((48, 40, 3), (40, 200, 40), np.uint8)
    cv2.imwrite(str(work / "photo.png"), img)
    c = mf.read_character(BOY)
    c.sketch("mean").background = "photo.png"
    mf.write_character(work / "boy.json", c)
    out = tmp_path / "svg"
    assert run("export-svg", work / "boy.json", "-o", out)[0] == 0
    text = (out / "mean.svg").read_text()
    assert 'xlink:href="../char/photo.png"' in text and 'sodipodi:insensitive="true"' in text
    assert "<image" not in (out / "+1.svg").read_text()
    rc, _, err = run("import-svg", out, "--model", MODEL, "-o", work / "back.json")
    assert rc == 0, err
    back = mf.read_character(work / "back.json")
    assert back.sketch("mean").background == "photo.png" and back.sketch("+1").background is None
    assert back.landmarks == c.landmarks
