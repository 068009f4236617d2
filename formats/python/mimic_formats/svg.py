"""A 2D character's sketches as SVG (see ``formats/SPEC.md``, "SVG sketches").

One file per slot (``mean.svg``, ``+1.svg``, ``-1.svg``, …, in a folder) or one
file with a layer per slot (``<g inkscape:groupmode="layer"
inkscape:label="+1">``). Each path is a stroke and its nodes are landmarks;
control points are not kept (the renderer draws its own centripetal
Catmull-Rom curve through the nodes, and the writer writes that curve's cubic
Béziers, so an SVG editor shows what mimic draws). The SVG geometry (transforms,
relative commands, units) is read with ``svgelements``.

Examples
--------
>>> import tempfile, os, numpy as np
>>> from mimic_formats import Character, ModelRef, Sketch, Stroke
>>> c = Character("dot", 2, (100.0, 80.0), ModelRef("m.npz", 0, "paper38", np.zeros(0)),
...               ["a", "b", "c"], [Stroke([0, 1, 2], width=3.0, color="#102030")],
...               [Sketch("mean", np.array([[10.0, 10.0], [50.0, 40.0], [90.0, 10.0]]))])
>>> d = tempfile.mkdtemp()
>>> write_character_svg(d, c)
>>> back, copied = read_character_svg(d, c.model)
>>> back.landmarks, back.strokes[0].color, float(back.sketch("mean").landmarks[1, 0])
(['a', 'b', 'c'], '#102030', 50.0)
"""

from __future__ import annotations

import io
import os
import re
import xml.etree.ElementTree as ET
from pathlib import Path
from urllib.parse import quote, unquote

import numpy as np

from .atomic import atomic_write_text
from .character import Character, Sketch, Stroke, slot_names
from .errors import FormatError

__all__ = ["MIMIC_NS", "SHARED_TOLERANCE", "read_character_svg", "write_character_svg", "is_svg_path"]

SVG_NS = "http://www.w3.org/2000/svg"
INKSCAPE_NS = "http://www.inkscape.org/namespaces/inkscape"
SODIPODI_NS = "http://sodipodi.sourceforge.net/DTD/sodipodi-0.dtd"
XLINK_NS = "http://www.w3.org/1999/xlink"
#: The namespace of mimic's own attributes (names, order, ties, flags).
MIMIC_NS = "https://mimic.invalid/ns/svg/1"
#: Two nodes naming one landmark must lie this close (character pixels).
SHARED_TOLERANCE = 0.01
_SLOT = re.compile(r"mean|[+-][1-9][0-9]*")
#: Attribute the reader puts on each slot's layer so that every path knows its slot.
_SLOT_MARK = "data-mimic-slot-index"


def _m(name):
    return f"{{{MIMIC_NS}}}{name}"


def _ink(name):
    return f"{{{INKSCAPE_NS}}}{name}"


def is_svg_path(path) -> bool:
    """Whether ``path`` names SVG sketches: a file ending in ``.svg`` or a folder."""
    p = Path(path)
    return p.suffix.lower() == ".svg" or p.is_dir()


# ---------------------------------------------------------------- reading


def _names(text):
    return [unquote(t) for t in text.split()]


def _slot_layers(root):
    """The layers labelled by a slot name, as (slot, element)."""
    out = []
    for g in root.iter(f"{{{SVG_NS}}}g"):
        if g.get(_ink("groupmode")) == "layer" and _SLOT.fullmatch((g.get(_ink("label")) or "").strip()):
            out.append((g.get(_ink("label")).strip(), g))
    return out


def _show(el):
    """Remove ``display:none`` (hidden Inkscape layers still hold their slot)."""
    if el.get("display") == "none":
        del el.attrib["display"]
    style = el.get("style")
    if style:
        el.set("style", ";".join(p for p in style.split(";") if p.replace(" ", "") != "display:none"))


def _parse_xml(path):
    """The file's XML, every layer shown (a layer hidden in the editor still holds its sketch)."""
    try:
        tree = ET.parse(path)
    except ET.ParseError as exc:
        raise FormatError(path, "<svg>", "well-formed SVG (XML)", str(exc)) from None
    for g in tree.getroot().iter(f"{{{SVG_NS}}}g"):
        if g.get(_ink("groupmode")) == "layer":
            _show(g)
    return tree


def _sources(path):
    """[(file, slot, meta element, tree, slot index or None)] for a folder or a file."""
    p = Path(path)
    if p.is_dir():
        files = sorted(f for f in p.iterdir() if f.suffix.lower() == ".svg" and _SLOT.fullmatch(f.stem))
        if not files:
            raise FormatError(path, "<folder>", "SVG files named by slot (mean.svg, +1.svg, -1.svg, …)", "none")
        out = []
        for f in files:
            tree = _parse_xml(f)
            own = [g for slot, g in _slot_layers(tree.getroot()) if slot == f.stem]
            out.append((str(f), f.stem, own[0] if own else tree.getroot(), tree, None))
        return out
    if not p.is_file():
        raise FormatError(path, "<file>", "an SVG file or a folder of them", "nothing there")
    tree = _parse_xml(p)
    layers = _slot_layers(tree.getroot())
    if not layers:
        slot = p.stem if _SLOT.fullmatch(p.stem) else "mean"
        return [(str(p), slot, tree.getroot(), tree, None)]
    seen = set()
    out = []
    for i, (slot, g) in enumerate(layers):
        if slot in seen:
            raise FormatError(path, f"layer '{slot}'", "one layer per slot", "two layers with this label")
        seen.add(slot)
        g.set(_SLOT_MARK, str(i))
        out.append((str(p), slot, g, tree, i))
    return out


def _nodes(el, file, slot, key):
    """The nodes of one path (segment end points) and whether it is closed."""
    import svgelements as se

    pts, closed, moves = [], False, 0
    for seg in el:
        if isinstance(seg, se.Move):
            moves += 1
            if moves > 1:
                raise FormatError(
                    file,
                    f"slot {slot}, path #{key}",
                    "one subpath per stroke (Path > Break Apart in Inkscape)",
                    "several",
                )
            pts.append((seg.end.x, seg.end.y))
        elif isinstance(seg, se.Close):
            closed = True
        elif seg.end is not None:
            pts.append((seg.end.x, seg.end.y))
    if closed and len(pts) > 1 and np.hypot(pts[0][0] - pts[-1][0], pts[0][1] - pts[-1][1]) <= 1e-6:
        pts.pop()
    if len(pts) < 2:
        raise FormatError(file, f"slot {slot}, path #{key}", "a path with at least 2 nodes", str(len(pts)))
    return np.asarray(pts, dtype=np.float64), closed


def _color(c):
    if c is None or c.value is None:
        return None
    a = c.alpha
    return f"#{c.red:02x}{c.green:02x}{c.blue:02x}" + ("" if a == 255 else f"{a:02x}")


def _read_slot(file, slot, tree, index):
    """(canvas, [(key, nodes, closed, width, color, fill, names)], [(name, xy)]) of one slot."""
    import svgelements as se

    data = ET.tostring(tree.getroot())
    try:
        doc = se.SVG.parse(io.BytesIO(data), reify=True)
    except Exception as exc:  # svgelements raises many kinds on bad input
        raise FormatError(file, "<svg>", "an SVG svgelements can read", f"{type(exc).__name__}: {exc}") from None
    canvas = (float(doc.width or 0), float(doc.height or 0))
    paths, marks, keys = [], [], set()
    for i, el in enumerate(doc.elements()):
        if not isinstance(el, se.Shape):
            continue
        if index is not None and el.values.get(_SLOT_MARK) != str(index):
            if el.values.get(_SLOT_MARK) is None:
                raise FormatError(
                    file,
                    f"path #{el.id or i}",
                    "every path inside a layer named by a slot (mean, +1, -1, …)",
                    "a path outside them",
                )
            continue
        mark = (
            (el.values.get("attributes") or {}).get(_m("landmark")) if isinstance(el, se.Circle | se.Ellipse) else None
        )
        if mark:
            x0, y0, x1, y1 = se.Path(el).bbox()
            marks.append((unquote(mark), np.array([(x0 + x1) / 2, (y0 + y1) / 2])))
            continue
        path = el if isinstance(el, se.Path) else se.Path(el)
        own = el.values.get("attributes") or {}
        key = own.get(_m("stroke")) or own.get(_ink("label")) or el.id or f"path{i}"
        if key in keys:
            raise FormatError(file, f"slot {slot}, path #{key}", "each path once", "two paths with this id")
        keys.add(key)
        nodes, closed = _nodes(path, file, slot, key)
        color = _color(el.stroke)
        width = float(el.implicit_stroke_width or 0)
        if color is None or not width > 0:
            raise FormatError(file, f"slot {slot}, path #{key}", "a stroke colour and a stroke width > 0", "no stroke")
        names = own.get(_m("landmarks"))
        names = _names(names) if names else None
        if names is not None and len(names) != len(nodes):
            raise FormatError(
                file,
                f"slot {slot}, path #{key}",
                f"{len(names)} nodes (its mimic:landmarks names {len(names)})",
                f"{len(nodes)} nodes",
            )
        paths.append((key, nodes, closed, width, color, _color(el.fill), names))
    return canvas, paths, marks


def _match(key, mean_keys):
    """A slot's path key as the mean's: Inkscape gives a duplicated layer's
    paths ids with a suffix (``path12`` -> ``path12-3``), dropped here."""
    k = key
    while k not in mean_keys and re.search(r"-[0-9]+$", k):
        k = re.sub(r"-[0-9]+$", "", k)
    return k if k in mean_keys else key


def _slot_points(file, slot, paths, marks, index_of, l):
    """The slot's landmark positions (l, 2); shared names must agree."""
    xy = np.full((l, 2), np.nan)
    where = [None] * l
    for key, nodes, *_rest, names in paths:
        for j, name in enumerate(names):
            k = index_of[name]
            if where[k] is not None and np.hypot(*(xy[k] - nodes[j])) > SHARED_TOLERANCE:
                raise FormatError(
                    file,
                    f"slot {slot}, path #{key}, node {j}",
                    f"landmark '{name}' where path #{where[k]} puts it ({xy[k][0]:.3f}, {xy[k][1]:.3f})",
                    f"({nodes[j][0]:.3f}, {nodes[j][1]:.3f})",
                )
            if where[k] is None:
                xy[k], where[k] = nodes[j], key
    for name, p in marks:
        k = index_of.get(name)
        if k is not None and where[k] is None:
            xy[k], where[k] = p, f"mark {name}"
    return xy


def read_character_svg(path, model) -> tuple[Character, list]:
    """A 2D character from SVG sketches (a folder of slot files, or one layered file).

    Parameters
    ----------
    path : str or os.PathLike
        A folder holding ``mean.svg``, ``+1.svg``, … or one ``.svg`` file whose
        layers are labelled by slot (a file without such layers is the mean,
        or the slot its name says).
    model : ModelRef
        The expression model the character is drawn against; its ``m`` says
        which slots there are.

    Returns
    -------
    (Character, list of str)
        The character (``imitation`` None) with its 2m+1 sketches in canonical
        order, and the ± slots the SVG lacked: those hold copies of the mean,
        marked ``edited = False``, for ``modeler prefill`` to fill.

    Raises
    ------
    FormatError
        Naming the file, the slot and the path: a slot lacking a path of the
        mean (or having one the mean lacks, or other node counts), a path with
        several subpaths or no stroke, disagreeing shared nodes, slots beyond m.
    """
    sources = _sources(path)
    wanted = slot_names(int(model.m))
    read = {}
    for file, slot, meta, tree, index in sources:
        if slot not in wanted:
            raise FormatError(file, f"slot {slot}", f"a slot of the model's m = {model.m} ({', '.join(wanted)})", slot)
        read[slot] = (file, meta, *_read_slot(file, slot, tree, index))
    if "mean" not in read:
        raise FormatError(path, "slot mean", "a mean sketch (mean.svg, or a layer labelled 'mean')", "none")
    mean_keys = {p[0] for p in read["mean"][3]}
    for slot, (file, meta, canvas, paths, marks) in read.items():
        named = []
        for key, nodes, *rest, names in paths:
            key = key if slot == "mean" else _match(key, mean_keys)
            named.append((key, nodes, *rest, names or [f"{key}_{j}" for j in range(len(nodes))]))
        read[slot] = (file, meta, canvas, named, marks)
    mfile, mmeta, canvas, mpaths, mmarks = read["mean"]
    root = sources[0][3].getroot()
    if not (canvas[0] > 0 and canvas[1] > 0):
        raise FormatError(mfile, "<svg> width, height", "a drawing area > 0", f"{canvas[0]} x {canvas[1]}")
    found = []
    for _key, _n, _c, _w, _col, _f, names in mpaths:
        found += [n for n in names if n not in found]
    found += [n for n, _p in mmarks if n not in found]
    order = _names(root.get(_m("landmark-order"), ""))
    landmarks = [n for n in order if n in found] + [n for n in found if n not in order]
    index_of = {n: i for i, n in enumerate(landmarks)}
    strokes = [
        Stroke([index_of[n] for n in names], closed, width, color, fill)
        for _k, _n, closed, width, color, fill, names in mpaths
    ]
    shape = {k: (len(n), names) for k, n, *_r, names in mpaths}
    sketches, copied = [], []
    mean_xy = _slot_points(mfile, "mean", mpaths, mmarks, index_of, len(landmarks))
    for slot in wanted:
        if slot not in read:
            copied.append(slot)
            sketches.append(Sketch(slot, mean_xy.copy(), None, False))
            continue
        file, meta, _canvas, paths, marks = read[slot]
        have = {k: (len(n), names) for k, n, *_r, names in paths}
        for key, (count, names) in shape.items():
            if key not in have:
                raise FormatError(file, f"slot {slot}, path #{key}", "every path of the mean sketch", "missing")
            if have[key][0] != count:
                raise FormatError(
                    file, f"slot {slot}, path #{key}", f"{count} nodes, as in the mean", str(have[key][0])
                )
            if have[key][1] != names:
                raise FormatError(file, f"slot {slot}, path #{key}", "the mean's landmark names", "other names")
        for key in have:
            if key not in shape:
                raise FormatError(file, f"slot {slot}, path #{key}", "only paths the mean sketch has", "an extra path")
        mark_names = {n for n, _p in marks}
        for n, _p in mmarks:
            if n not in mark_names and not any(n in nm for *_r, nm in paths):
                raise FormatError(file, f"slot {slot}, mark '{n}'", "every landmark mark of the mean sketch", "missing")
        xy = _slot_points(file, slot, paths, marks, index_of, len(landmarks))
        edited = meta.get(_m("edited"))
        # "false" was a tool's fill when written; the SVG may have been edited
        # since, so it comes back as unknown (Character.is_edited decides).
        sketches.append(Sketch(slot, xy, meta.get(_m("background")) or None, True if edited == "true" else None))
    if read["mean"][1].get(_m("edited")) == "true":
        sketches[0].edited = True
    sketches[0].background = mmeta.get(_m("background")) or None
    corr = root.get(_m("correspondence"))
    pairs = None
    if corr:
        pairs = []
        for t in corr.split():
            a, _, b = t.partition("=")
            if unquote(a) in index_of:
                pairs.append((unquote(a), unquote(b)))
    name = root.get(_m("name")) or (Path(path).stem if Path(path).is_file() else Path(path).resolve().name)
    c = Character(name, 2, canvas, model, landmarks, strokes, sketches, None, None, pairs or None)
    return c, copied


# ---------------------------------------------------------------- writing


def _num(v):
    s = f"{float(v):.6f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def _catmull_rom_controls(p0, p1, p2, p3):
    """The renderer's centripetal Catmull-Rom segment p1 → p2 as Bézier controls
    (``mimic_tracker::render::catmull_rom_controls``)."""
    d1 = np.sqrt(np.hypot(*(p1 - p0)))
    d2 = np.sqrt(np.hypot(*(p2 - p1)))
    d3 = np.sqrt(np.hypot(*(p3 - p2)))
    if d1 > 1e-12 and d2 > 1e-12:
        b1 = (d1 * d1 * p2 - d2 * d2 * p0 + (2 * d1 * d1 + 3 * d1 * d2 + d2 * d2) * p1) / (3 * d1 * (d1 + d2))
    else:
        b1 = p1 + (p2 - p1) / 3
    if d3 > 1e-12 and d2 > 1e-12:
        b2 = (d3 * d3 * p1 - d2 * d2 * p3 + (2 * d3 * d3 + 3 * d3 * d2 + d2 * d2) * p2) / (3 * d3 * (d3 + d2))
    else:
        b2 = p2 + (p1 - p2) / 3
    return b1, b2


def _path_d(pts, closed):
    """``d`` of the curve the renderer draws through ``pts``: one node per landmark."""
    n = len(pts)
    d = [f"M {_num(pts[0][0])},{_num(pts[0][1])}"]
    if n == 2 or (n < 3 and closed):
        d.append(f"L {_num(pts[1][0])},{_num(pts[1][1])}")
        return " ".join(d) + (" Z" if closed else "")

    def get(i):
        if closed:
            return pts[i % n]
        if i < 0:
            return 2 * pts[0] - pts[1]
        if i >= n:
            return 2 * pts[n - 1] - pts[n - 2]
        return pts[i]

    for i in range(n if closed else n - 1):
        b1, b2 = _catmull_rom_controls(get(i - 1), get(i), get(i + 1), get(i + 2))
        p2 = pts[(i + 1) % n]
        d.append(f"C {_num(b1[0])},{_num(b1[1])} {_num(b2[0])},{_num(b2[1])} {_num(p2[0])},{_num(p2[1])}")
    if closed:
        d.append("Z")
    return " ".join(d)


def _paint(kind, color):
    if color is None:
        return [f"{kind}:none"]
    out = [f"{kind}:{color[:7].lower()}"]
    if len(color) == 9:
        out.append(f"{kind}-opacity:{_num(int(color[7:9], 16) / 255)}")
    return out


def _stroke_keys(c):
    """Readable, unique path ids: the strokes' landmark names' common word
    prefix (``brow_r_outer``, ``brow_r_mid`` -> ``brow_r``), else the first
    name's first word; ``_2``, ``_3``, … when taken."""
    keys = []
    for i, s in enumerate(c.strokes):
        names = [c.landmarks[k] for k in s.points]
        pre = os.path.commonprefix(names)
        if not all(n == pre or n[len(pre) : len(pre) + 1] in ("_", "") for n in names):
            pre = pre[: pre.rfind("_")] if "_" in pre else ""
        base = re.sub(r"[^A-Za-z0-9_-]", "_", pre.rstrip("_") or names[0].split("_")[0]) or f"stroke{i}"
        if base[0].isdigit() or base[0] == "-":
            base = f"s{base}"
        key, n = base, 2
        while key in keys:
            key, n = f"{base}_{n}", n + 1
        keys.append(key)
    return keys


def _layer(c, sketch, keys, id_prefix, href=None):
    lid = "slot_" + sketch.slot.replace("+", "p").replace("-", "m")
    g = ET.Element(f"{{{SVG_NS}}}g", {"id": lid, _ink("groupmode"): "layer", _ink("label"): sketch.slot})
    if sketch.background:
        g.set(_m("background"), sketch.background)
    if sketch.edited is not None:
        g.set(_m("edited"), "true" if sketch.edited else "false")
    if href is not None:
        # The picture to draw over, locked; the reader ignores images.
        w, h = (float(v) for v in c.canvas)
        ET.SubElement(
            g,
            f"{{{SVG_NS}}}image",
            {
                "id": f"{id_prefix}background",
                f"{{{XLINK_NS}}}href": href,
                "x": "0",
                "y": "0",
                "width": _num(w),
                "height": _num(h),
                "preserveAspectRatio": "none",
                f"{{{SODIPODI_NS}}}insensitive": "true",
            },
        )
    xy = np.asarray(sketch.landmarks, dtype=np.float64)[:, :2]
    for s, key in zip(c.strokes, keys):
        style = _paint("fill", s.fill) + _paint("stroke", s.color)
        style += [f"stroke-width:{_num(s.width)}", "stroke-linecap:round", "stroke-linejoin:round"]
        ET.SubElement(
            g,
            f"{{{SVG_NS}}}path",
            {
                "id": f"{id_prefix}{key}",
                _ink("label"): key,
                _m("stroke"): key,
                _m("landmarks"): " ".join(quote(c.landmarks[k], safe="") for k in s.points),
                "style": ";".join(style),
                "d": _path_d(xy[s.points], s.closed),
            },
        )
    used = {k for s in c.strokes for k in s.points}
    for k, name in enumerate(c.landmarks):
        if k not in used:
            ET.SubElement(
                g,
                f"{{{SVG_NS}}}circle",
                {
                    "id": f"{id_prefix}mark_{re.sub(r'[^A-Za-z0-9_-]', '_', name)}",
                    _m("landmark"): quote(name, safe=""),
                    "cx": _num(xy[k, 0]),
                    "cy": _num(xy[k, 1]),
                    "r": "2",
                    "style": "fill:#ff00ff;fill-opacity:0.6;stroke:none",
                },
            )
    return g


def _href(background, base, svg_dir):
    """The background's address from the SVG's folder (its path is relative to
    the character's folder `base`); None without a background or a base."""
    if not background or base is None:
        return None
    target = Path(background) if Path(background).is_absolute() else Path(base) / background
    try:
        return Path(os.path.relpath(target, svg_dir)).as_posix()
    except ValueError:  # another drive (Windows)
        return target.as_posix()


def _document(c, sketches, layered, base=None, svg_dir="."):
    ET.register_namespace("", SVG_NS)
    ET.register_namespace("inkscape", INKSCAPE_NS)
    ET.register_namespace("sodipodi", SODIPODI_NS)
    ET.register_namespace("xlink", XLINK_NS)
    ET.register_namespace("mimic", MIMIC_NS)
    w, h = (float(v) for v in c.canvas)
    root = ET.Element(
        f"{{{SVG_NS}}}svg",
        {"width": _num(w), "height": _num(h), "viewBox": f"0 0 {_num(w)} {_num(h)}", "version": "1.1"},
    )
    root.set(_m("name"), c.name)
    root.set(_m("landmark-order"), " ".join(quote(n, safe="") for n in c.landmarks))
    if c.correspondence:
        root.set(
            _m("correspondence"), " ".join(f"{quote(a, safe='')}={quote(b, safe='')}" for a, b in c.correspondence)
        )
    keys = _stroke_keys(c)
    for i, s in enumerate(sketches):
        prefix = ("slot_" + s.slot.replace("+", "p").replace("-", "m") + "_") if layered else ""
        g = _layer(c, s, keys, prefix, _href(s.background, base, svg_dir))
        if layered and i > 0:
            g.set("style", "display:none")
        root.append(g)
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8" standalone="no"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def write_character_svg(path, c: Character, base=None) -> None:
    """Write a 2D character's sketches as SVG, atomically, file by file.

    ``path`` ending in ``.svg``: one file, a layer per slot (the mean shown,
    the others hidden). Otherwise a folder (made if missing): ``mean.svg``,
    ``+1.svg``, ``-1.svg``, … one per slot, each with one layer.

    ``base``: the folder the sketches' backgrounds are relative to (the
    character file's); given, each slot with a background shows it under the
    strokes as a locked ``<image>`` (the reader ignores images and keeps
    ``mimic:background``).
    """
    if c.dims != 2:
        raise FormatError(path, "dims", "a 2D character (SVG holds line sketches)", str(c.dims))
    p = Path(path)
    if p.suffix.lower() == ".svg":
        atomic_write_text(p, _document(c, c.sketches, True, base, p.resolve().parent))
        return
    if p.exists() and not p.is_dir():
        raise FormatError(path, "<folder>", "a folder for the slot files (or a name ending in .svg)", "a file")
    p.mkdir(exist_ok=True)
    for s in c.sketches:
        atomic_write_text(p / f"{s.slot}.svg", _document(c, [s], False, base, p.resolve()))
