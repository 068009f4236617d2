"""The ``modeler`` command: build expression models, report on them, derive
character imitation models (2D sketches, pre-filled sketches, 3D meshes),
render characters and classify expressions.  This module parses the command
line and dispatches; the commands live by topic in `modeler._cmd_model`,
`modeler._cmd_character` and `modeler._cmd_face`.

A thin layer over the math modules and `mimic_formats`.  Every user mistake
ends as one line on stderr and exit status 2 -- never a traceback.
"""

import argparse
import contextlib
import sys

from . import _cmd_character, _cmd_face, _cmd_model, _cmd_svg, _formats
from .errors import ModelerError


def _output(parser, metavar):
    """The required ``-o/--output`` of a subcommand."""
    parser.add_argument("-o", "--output", required=True, metavar=metavar)


def _model(parser):
    """The required ``--model MODEL.npz`` (the face's expression model) of a subcommand."""
    parser.add_argument("--model", required=True, metavar="MODEL.npz")


def _args_build(b):
    """build an expression model from samples

    Align the samples to their mean, run PCA and keep the modes that hold --variance of the total (or --modes).
    """
    b.add_argument(
        "inputs",
        nargs="+",
        metavar="INPUT",
        help="sample set JSON, folder of .pts files, mimic track CSV, or dlib reference track (*.ref68.csv)",
    )
    b.add_argument(
        "--scheme",
        metavar="NAME",
        help="landmark scheme: built-in name or scheme file (default: the inputs' own, else paper38)",
    )
    g = b.add_mutually_exclusive_group()
    g.add_argument("--variance", type=float, default=0.97, help="fraction of the variance to keep (default 0.97)")
    g.add_argument("--modes", type=int, metavar="M", help="keep exactly M modes")
    b.add_argument(
        "--accepted-only",
        action="store_true",
        help="from sample sets take 'accepted' samples only, not 'corrected' ones",
    )
    b.add_argument(
        "--max-per-input",
        type=int,
        metavar="N",
        help="at most N shapes from each input, evenly spaced, so that one long video does not outweigh the others",
    )
    _output(b, "MODEL.npz")
    b.add_argument("-q", "--quiet", action="store_true", help="no progress on stderr")


def _args_report(r):
    """variance table, scree plot and eigen-expression sheet

    Write variance.md, scree.png, modes.png and index.md; with --samples also the worst-explained samples.
    """
    r.add_argument("model", metavar="MODEL")
    _output(r, "DIR")
    r.add_argument("--samples", nargs="+", metavar="INPUT", help="score these inputs (as for build) against the model")
    r.add_argument("--accepted-only", action="store_true")
    r.add_argument("--worst", type=int, default=8, metavar="K", help="how many worst samples to show (default 8)")
    r.add_argument("-q", "--quiet", action="store_true")


def _args_character(c):
    """derive a character's imitation model

    Read a character whose 2m+1 sketches are drawn, derive the imitation model (eq. 11-12) and write the character
    with its 'imitation' block filled.
    """
    c.add_argument("sketches", metavar="SKETCHES.json")
    _model(c)
    _output(c, "CHARACTER.json")
    c.add_argument(
        "--asymmetric",
        action="store_true",
        help="model +i and -i halves separately, so the character passes through all three sketches of each mode",
    )
    c.add_argument(
        "--allow-static",
        action="store_true",
        help="write the character even when it does not move for some mode "
        "(sketches +k and -k equal the mean); by default that is an error",
    )


def _args_prefill(f):
    """pre-fill a character's 2m sketches from its mean

    Carry every eigen-expression of the face model over to the character's mean sketch with a thin-plate spline
    warp, write the 2m+1 sketches and build the imitation model. The input is a character file whose 'mean' sketch
    is drawn; slots edited by hand are kept (see --replace-edited). Writing over the input keeps a backup
    (INPUT.bak, or INPUT.bak.2, ...) first. SVG on either side: an SVG mean sketch (a .svg file, or a folder holding
    mean.svg) in, and/or with OUTPUT ending in .svg or '/' (or an existing folder) the slots written as SVG to
    correct (formats/SPEC.md, 'SVG sketches').
    """
    f.add_argument("mean_sketch", metavar="MEAN_SKETCH.json|.svg|DIR")
    _model(f)
    f.add_argument(
        "--correspondence",
        metavar="FILE.json",
        help='{"pairs": [[character_landmark, face_point], ...]} '
        "(default: the character's own 'correspondence', else "
        "landmarks named like face points, else a bounding-box fit)",
    )
    _output(f, "CHARACTER.json")
    f.add_argument(
        "--replace-edited",
        action="store_true",
        help="pre-fill the slots edited by hand too (by default they are kept)",
    )


def _args_character3d(t):
    """a 3D (mesh) character and its imitation model

    Read a mean mesh and its 2m targets plus<k>.<ext>, minus<k>.<ext> (k = 1..m; OBJ, PLY, GLB, glTF, STL, OFF; same
    vertices in the same order), or pre-fill the targets from the face model without --targets, and write a dims = 3
    character. A .glb/.gltf head without --targets brings its own: its morph targets (shape keys) named +1, -1, ...
    +m, -m (or see --target-slots), the base mesh being the mean.
    """
    t.add_argument("mean_mesh", metavar="MEAN_MESH")
    t.add_argument("--targets", metavar="DIR", help="folder of plus1.obj, minus1.obj, ... plusM, minusM")
    _model(t)
    t.add_argument(
        "--correspondence",
        metavar="FILE.json",
        help="pre-filling only: pairs of vertex names 'v<index>' "
        "and face points (default: bounding-box fit of the "
        "mesh's x, y)",
    )
    t.add_argument(
        "--target-slots",
        metavar="FILE.json",
        help='a .glb/.gltf head: its morph targets tied to slots, {"Smile": "+1", "Frown": "-1", ...} '
        "(default: the targets are named +1, -1, ...)",
    )
    t.add_argument("--canvas", default="640x480", metavar="WxH", help="render viewport (default 640x480)")
    t.add_argument("--name", help="character name (default: the mesh's stem)")
    _output(t, "CHARACTER.json")


def _args_render(d):
    """draw a character: slot sheet, or frames from a track

    Without --track: a PNG sheet of the 2m+1 slots. With --track: one frame per track row, driven by its e columns
    (lost rows greyed), as PNGs in the folder OUT or an MP4 when OUT ends in .mp4, or (3D characters) an animated
    glTF when OUT ends in .glb.
    """
    d.add_argument("character", metavar="CHARACTER.json")
    d.add_argument("--track", metavar="TRACK.csv")
    d.add_argument(
        "--model", metavar="MODEL.npz", help="take the face eigenvalues from this model instead of the character's copy"
    )
    d.add_argument("--fps", type=float, help="MP4 / glTF frame rate (default: from the track's timestamps, else 25)")
    _output(d, "OUT")


def _args_classify(k):
    """expression classes: nearest class mean in e / sigma

    Project labelled samples into expression space, fit a nearest-class-mean classifier (Mahalanobis metric of the
    model) and report its stratified k-fold accuracy and the chance level.
    """
    k.add_argument(
        "train",
        metavar="TRAIN",
        help="sample set JSON (labels keyed by sample id), .pts "
        "folder, reference track, or mimic track CSV (labels "
        "keyed by frame)",
    )
    k.add_argument("--labels", required=True, metavar="LABELS.json")
    k.add_argument(
        "--model",
        metavar="MODEL.npz",
        help="project the points with this model (needed except for a track with e columns)",
    )
    k.add_argument("--folds", type=int, default=5, metavar="K", help="cross-validation folds (default 5)")
    k.add_argument("-o", "--output", metavar="CLASSIFIER.json")


def _args_fit_map(fm):
    """learn the map from face-mesh vertices to the 68 iBUG points

    Learn the landmark map of the person-independent fit (SPEC 'landmark map'): each iBUG point a weighted sum of a
    few mesh vertices, from faces whose points are known. With --refine, add the map's appearance refinement to
    --base instead: a ridge regression from the features 'tracker fit --features-out' wrote for the same faces
    (taken with --base) to the points' correction.
    """
    fm.add_argument("--table", action="store_true", help="write the published one-to-one table instead (no training)")
    fm.add_argument("--mesh", metavar="DIR", help="folder of 468-point .pts files (tracker fit --mesh-out)")
    fm.add_argument("--points", metavar="DIR", help="folder of 68-point .pts files of the same faces, same names")
    fm.add_argument("--neighbours", type=int, default=16, metavar="K", help="vertices per point (default 16)")
    fm.add_argument("--ridge", type=float, default=1e-3, help="pull towards the published table (default 1e-3)")
    fm.add_argument("--refine", metavar="DIR", help="folder of mimic.fit_features .npz files, named as --points")
    fm.add_argument("--base", metavar="MAP.npz", help="with --refine: the map the features were taken with")
    fm.add_argument(
        "--refine-ridge", type=float, default=0.1, help="with --refine: ridge per training face (default 0.1)"
    )
    fm.add_argument(
        "--refine-neighbours",
        type=int,
        default=None,
        metavar="K",
        help="with --refine: a point's correction reads only its K nearest points' features (default: all points')",
    )
    _output(fm, "FIT.npz")


def _args_import_svg(s):
    """a character from SVG sketches (Inkscape, Illustrator)

    Read a character's sketches from SVG: a folder of slot files (mean.svg, +1.svg, -1.svg, ...) or one file with a
    layer per slot (labelled mean, +1, -1, ...). Each path is a stroke, its nodes are the landmarks
    (formats/SPEC.md, 'SVG sketches'). Slots the SVG lacks are copies of the mean; then run 'modeler character' or
    'modeler prefill'.
    """
    s.add_argument("source", metavar="DIR_OR_FILE")
    _model(s)
    _output(s, "CHARACTER.json")
    s.add_argument("--name", help="the character's name (default: the SVG's, else the file or folder name)")


def _args_export_svg(s):
    """a character's sketches as SVG files to edit

    Write a 2D character's sketches as SVG that Inkscape opens, edits and saves back: a folder of slot files
    (mean.svg, +1.svg, ...), or with a name ending in .svg one file with a layer per slot. 'modeler import-svg'
    reads them back.
    """
    s.add_argument("character", metavar="CHARACTER.json")
    _output(s, "DIR_OR_FILE.svg")


#: The subcommands, in the order `modeler --help` lists them: the name, the
#: function adding the arguments (its docstring: the help line, then the
#: description) and the one running the command.
_COMMANDS = (
    ("build", _args_build, _cmd_model.cmd_build),
    ("report", _args_report, _cmd_model.cmd_report),
    ("character", _args_character, _cmd_character.cmd_character),
    ("prefill", _args_prefill, _cmd_svg.cmd_prefill),
    ("character3d", _args_character3d, _cmd_character.cmd_character3d),
    ("render", _args_render, _cmd_character.cmd_render),
    ("classify", _args_classify, _cmd_face.cmd_classify),
    ("fit-map", _args_fit_map, _cmd_face.cmd_fit_map),
    ("import-svg", _args_import_svg, _cmd_svg.cmd_import_svg),
    ("export-svg", _args_export_svg, _cmd_svg.cmd_export_svg),
)


def _parser():
    p = argparse.ArgumentParser(
        prog="modeler",
        description="Expression models (Cao & Guo, section 3.1) and character imitation models (section 3.3).",
    )
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name, add_arguments, _ in _COMMANDS:
        # The function's docstring: the line `modeler --help` shows, then the command's
        # description (none under `python -OO`, which strips docstrings: the commands still run).
        help_, _, description = (add_arguments.__doc__ or "").partition("\n")
        add_arguments(sub.add_parser(name, help=help_, description=description))
    return p


def main(argv=None, out=None, err=None):
    """Run the command line; return the exit status (0 ok, 2 user error)."""
    out = sys.stdout if out is None else out
    err = sys.stderr if err is None else err
    parser = _parser()
    try:
        # argparse prints usage and its one-line error itself; send it to err.
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
            args = parser.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    fmt_error = _formats.format_error()
    try:
        run = next(run for name, _, run in _COMMANDS if name == args.command)
        return run(args, out, err)
    except (ModelerError, fmt_error) as exc:
        print(f"modeler: error: {exc}", file=err)
        return 2
    except OSError as exc:
        name = exc.filename or ""
        print(f"modeler: error: {name + ': ' if name else ''}{exc.strerror or exc}", file=err)
        return 2
    except KeyboardInterrupt:
        print("modeler: interrupted", file=err)
        return 130


if __name__ == "__main__":
    sys.exit(main())
