"""The SVG commands: ``import-svg`` (SVG sketches -> a character file) and
``export-svg`` (a character's slots -> SVG files an editor opens).

The conversion itself is `mimic_formats.svg` (see formats/SPEC.md, "SVG
sketches"); these commands only read, write and report. Errors are
`ModelerError` / `FormatError`, turned into one line and exit 2 by
`modeler.cli.main`.
"""

from pathlib import Path

from . import _formats
from ._files import _check_output, _model_ref, _read_model
from .errors import ModelerError


def read_svg_character(source, model_path, output, err):
    """A character from SVG sketches at `source`, drawn against the model at
    `model_path` (its path written relative to `output`); slots the SVG lacks
    hold copies of the mean (a note on `err` names them)."""
    model = _read_model(model_path)
    character, copied = _formats.get("read_character_svg")(source, _model_ref(model, model_path, output))
    if copied:
        print(
            f"modeler: note: {source}: no sketch for {', '.join(copied)}; they are copies of the mean "
            f"(pre-fill them with 'modeler prefill')",
            file=err,
        )
    return character, model


def write_svg_character(output, character, base=None):
    """Write `character`'s sketches as SVG: a folder of slot files, or one
    layered file when `output` ends in .svg; `base`: the folder the
    backgrounds are relative to (they are drawn under the strokes)."""
    outp = Path(output)
    if outp.suffix.lower() == ".svg":
        _check_output(outp)
    else:
        if outp.exists() and not outp.is_dir():
            raise ModelerError(f"{output}: exists and is not a folder (slot files go into a folder; or end it in .svg)")
        if not outp.resolve().parent.is_dir():
            raise ModelerError(f"{output}: folder {outp.resolve().parent} does not exist")
    _formats.get("write_character_svg")(outp, character, base)


def cmd_import_svg(args, out, err):
    """``modeler import-svg``: SVG sketches -> CHARACTER.json (no imitation yet)."""
    _check_output(args.output)
    if Path(args.output).suffix.lower() == ".svg":
        raise ModelerError(f"{args.output}: the output is a character file (.json); 'export-svg' writes SVG")
    character, _model = read_svg_character(args.source, args.model, args.output, err)
    if args.name:
        character.name = args.name
    _formats.get("write_character")(args.output, character)
    n_drawn = sum(1 for s in character.sketches if s.edited is not False)
    print(
        f"{args.output}: {len(character.sketches)} sketches ({n_drawn} from SVG), "
        f"{len(character.landmarks)} landmarks, {len(character.strokes)} strokes; "
        f"next: 'modeler character' (or 'modeler prefill')",
        file=out,
    )
    return 0


def cmd_export_svg(args, out, err):
    """``modeler export-svg``: CHARACTER.json -> one SVG per slot (or one layered file)."""
    character = _formats.get("read_character")(args.character)
    if character.dims != 2:
        raise ModelerError(f"{args.character}: is a 3D character (dims = 3); SVG holds 2D sketches only")
    write_svg_character(args.output, character, Path(args.character).resolve().parent)
    what = "one layer per slot" if Path(args.output).suffix.lower() == ".svg" else "one file per slot"
    print(f"{args.output}: {len(character.sketches)} sketches as SVG ({what})", file=out)
    return 0


def _svg_output(path):
    """Whether a prefill output names SVG: ``.svg``, an existing folder, or a name ending in '/'."""
    return Path(path).suffix.lower() == ".svg" or Path(path).is_dir() or str(path).endswith(("/", "\\"))


def cmd_prefill(args, out, err):
    """``modeler prefill`` with SVG on either side: an SVG mean sketch (a
    file or a folder holding mean.svg) in, and/or the pre-filled slots written
    as SVG (a folder, or one layered .svg) for the artist to correct.

    Plain JSON in and out is `_cmd_character.cmd_prefill` unchanged; with SVG
    the character passes through a JSON file in a temporary folder beside the
    output, and that command does the pre-filling.
    """
    import io
    import tempfile

    from . import _cmd_character
    from ._files import _keep_backup, _same_file

    is_svg = _formats.get("is_svg_path")
    svg_in, svg_out = is_svg(args.mean_sketch), _svg_output(args.output)
    if not (svg_in or svg_out):
        return _cmd_character.cmd_prefill(args, out, err)
    outp = Path(args.output)
    if svg_out:
        write_check = outp.resolve().parent
        if not write_check.is_dir():
            raise ModelerError(f"{args.output}: folder {write_check} does not exist")
    else:
        _check_output(outp)
    with tempfile.TemporaryDirectory(prefix=".prefill-svg.", dir=outp.resolve().parent) as tmp:
        sub = type(args)(**vars(args))
        if svg_in:
            sub.mean_sketch = str(Path(tmp) / "in.json")
            character, _model = read_svg_character(args.mean_sketch, args.model, sub.mean_sketch, io.StringIO())
            _formats.get("write_character")(sub.mean_sketch, character)
        if svg_out:
            sub.output = str(Path(tmp) / "out.json")
        buf = io.StringIO()
        rc = _cmd_character.cmd_prefill(sub, buf, err)
        if rc != 0:
            return rc
        if svg_out:
            if svg_in and outp.is_file() and _same_file(args.mean_sketch, outp):
                print(f"{_keep_backup(outp)}: backup of {outp} (pre-filled in place)", file=out)
            base = None if svg_in else Path(args.mean_sketch).resolve().parent
            write_svg_character(outp, _formats.get("read_character")(sub.output), base)
        text = buf.getvalue().replace(sub.output, str(args.output)).replace(sub.mean_sketch, str(args.mean_sketch))
        out.write(text)
        if svg_out:
            print(
                f"{args.output}: written as SVG (the imitation model is not kept in SVG: "
                f"'modeler import-svg' then 'modeler character' after correcting)",
                file=out,
            )
    return rc
