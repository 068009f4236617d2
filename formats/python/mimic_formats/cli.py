"""``mimic-formats``: check and convert mimic files (the same interface as the Rust binary).

Usage::

    mimic-formats check FILE [--kind KIND] [--same-as OTHER]
    mimic-formats convert IN OUT [--kind KIND]

``check`` prints a one-line summary and exits 0, or prints the error to stderr
and exits 1. ``--same-as`` also reads OTHER and compares the content (floats
within 1e-6 relative, float32 data within 1e-5), naming the first differing field.
``convert`` reads IN (of KIND, inferred when absent) and writes OUT: a shape goes
to ``.pts``, ``.ljson`` or points JSON by OUT's extension; anything else is
rewritten as the same kind.
"""

from __future__ import annotations

import argparse
import sys

from .compare import first_difference
from .errors import FormatError
from .kinds import KINDS, output_kind, read_any, summary, write_any

_SHAPES = ("points", "pts", "ljson")


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="mimic-formats", description="Check and convert mimic files (formats/SPEC.md).")
    sub = ap.add_subparsers(dest="cmd", required=True)
    c = sub.add_parser("check", help="validate a file and print a one-line summary")
    c.add_argument("file")
    c.add_argument("--kind", choices=KINDS)
    c.add_argument("--same-as", dest="same_as", metavar="OTHER", help="also compare the content with OTHER")
    v = sub.add_parser("convert", help="read IN and write OUT")
    v.add_argument("input", metavar="IN")
    v.add_argument("output", metavar="OUT")
    v.add_argument("--kind", choices=KINDS, help="kind of IN (inferred when absent)")
    return ap


def main(argv=None) -> int:
    """Run the CLI; returns the exit status (0 ok, 1 bad file, 2 bad usage).

    Examples
    --------
    >>> from mimic_formats import SCHEMES_DIR
    >>> main(["check", str(SCHEMES_DIR / "paper38.json")])  # doctest: +ELLIPSIS
    /...paper38.json: scheme paper38, 38 points, 5 groups, 9 lines, 15 mirror pairs
    0
    """
    args = _parser().parse_args(argv)
    try:
        if args.cmd == "check":
            kind, obj = read_any(args.file, args.kind)
            if args.same_as:
                # OTHER's kind is its own (a .pts may be compared with a points JSON),
                # but when FILE's kind is forced and OTHER is not a shape, use it too.
                other_kind = None if kind in _SHAPES else kind
                okind, other = read_any(args.same_as, other_kind)
                if (okind in _SHAPES) != (kind in _SHAPES) or (kind not in _SHAPES and okind != kind):
                    print(f"{args.file}: differs from {args.same_as}: kind {kind} vs {okind}", file=sys.stderr)
                    return 1
                diff = first_difference(obj, other)
                if diff:
                    print(f"{args.file}: differs from {args.same_as}: field '{diff}'", file=sys.stderr)
                    return 1
            print(summary(args.file, kind, obj) + (f"; same as {args.same_as}" if args.same_as else ""))
            return 0
        kind, obj = read_any(args.input, args.kind)
        out_kind = output_kind(kind, args.output)
        write_any(args.output, out_kind, obj)
        print(f"{args.input} -> {args.output} ({out_kind})")
        return 0
    except FormatError as exc:
        print(str(exc), file=sys.stderr)
        return 1
    except OSError as exc:  # an unwritable OUT, say
        print(f"{getattr(exc, 'filename', '') or ''}: {exc.strerror or exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
