"""Off-screen rendering of characters: slot sheets and track-driven frames.

2D characters are drawn by the tracker itself, through its Python module
`mimic_tracker` (built into the venv by scripts/deps): the same curves, the same
imitation (section 3.3) and the same head-pose transfer as ``tracker track
--character … --video-out``, so a track rendered here and there looks the same.
Rows where the face is lost repeat the last good shape, faded.

3D characters are drawn by the tracker too, slot sheets and tracks alike (its
mesh renderer, tracker/src/render3d.rs: the picture of ``tracker track
--video-out`` and the viewer). `track_shapes` and `pose_transforms` give a
track's meshes and head pose as arrays (for glTF).
"""

import tempfile
from pathlib import Path

import numpy as np

from . import _formats
from .character import character_shape
from .errors import ModelerError

__all__ = ["pose_transforms", "render_shape", "render_sheet", "render_track", "track_shapes"]

#: Longest side of one panel of a slot sheet, in pixels.
SHEET_PANEL = 320


def _tracker_module():
    """`mimic_tracker`, the tracker's Python module, which draws the characters."""
    try:
        import mimic_tracker
    except ImportError as exc:
        raise ModelerError(
            "characters are drawn by the tracker's Python module mimic_tracker, "
            f"which does not import ({exc}); build it with 'bash scripts/deps'"
        ) from None
    return mimic_tracker


# ------------------------------------------------------------ track -> shapes


def _sigma_v(character, eigenvalues=None):
    lam = np.asarray(character.model.eigenvalues if eigenvalues is None else eigenvalues, dtype=np.float64)
    return lam


def _checked_e(character, e):
    """`e` as an (F, m) float array, or the error a track that does not fit gives."""
    im = character.imitation
    if im is None:
        raise ModelerError("character: has no imitation model (run 'modeler character' or 'modeler prefill' first)")
    e = np.asarray(e, dtype=np.float64)
    m = int(np.asarray(im.modes).shape[0])
    if e.ndim != 2 or e.shape[1] != m:
        raise ModelerError(
            f"track: has {e.shape[-1] if e.ndim == 2 else 0} expression columns, the character's model has m = {m}"
        )
    return e


def track_shapes(character, e, success=None, eigenvalues=None, k=3.0):
    """Character shapes for every row of a track.

    Parameters
    ----------
    character : mimic_formats.Character
        With its ``imitation`` block.
    e : (F, m) array_like
        Expression vectors, NaN in lost rows.
    success : (F,) array_like of bool, optional
        False marks a lost row (as does a NaN in ``e``).
    eigenvalues : (m,) array_like, optional
        The face model's ``λ`` (default: the character's ``model``).
    k : float
        Clamp ``e_i`` to ``±kσ^V_i`` (eq. 7).

    Returns
    -------
    shapes : (F, l, d) ndarray
        A lost row repeats the last good row (the mean before the first).
    lost : (F,) bool ndarray

    Examples
    --------
    >>> import numpy as np, mimic_formats as mf
    >>> imi = mf.Imitation(np.zeros((1, 2)), np.array([[[1.0, 0.0]]]), np.array([2.0]))
    >>> ch = mf.Character("x", 2, (9.0, 9.0), mf.ModelRef("m.npz", 1, "paper38",
    ...                   np.array([4.0])), ["a"], [], [], None, imi)
    >>> s, lost = track_shapes(ch, [[2.0], [np.nan], [100.0]])  # 100 clamps to 3σ = 6
    >>> s[:, 0, 0].tolist(), lost.tolist()
    ([2.0, 2.0, 6.0], [False, True, False])
    """
    e = _checked_e(character, e)
    im = character.imitation
    lam = _sigma_v(character, eigenvalues)
    lost = ~np.all(np.isfinite(e), axis=1)
    if success is not None:
        lost |= ~np.asarray(success, dtype=bool)
    limit = k * np.sqrt(lam)
    shapes = np.empty((len(e),) + np.asarray(im.mean).shape)
    last = np.asarray(im.mean, dtype=np.float64)
    for t in range(len(e)):
        if not lost[t]:
            last = character_shape(
                np.clip(e[t], -limit, limit), lam, im.mean, im.modes, im.sigma, im.modes_negative, im.sigma_negative
            )
        shapes[t] = last
    return shapes, lost


def pose_transforms(pose, lost=None):
    """Per row, the roll (radians, clockwise in the image) and scale relative
    to the first row with a finite pose.

    Rows without a pose (lost, or NaN) repeat the last good one.

    Parameters
    ----------
    pose : (F, 4) array_like or None
        ``pose_x, pose_y, pose_scale, pose_roll`` (as in the track).
    lost : (F,) bool array_like, optional

    Returns
    -------
    roll, scale : (F,) ndarray
        All 0 and 1 without a pose.

    Examples
    --------
    >>> import numpy as np
    >>> r, s = pose_transforms([[0, 0, 2.0, 0.1], [0, 0, 3.0, 0.3], [np.nan] * 4])
    >>> np.round(r, 6).tolist(), s.tolist()
    ([0.0, 0.2, 0.2], [1.0, 1.5, 1.5])
    """
    if pose is None:
        return None, None
    pose = np.asarray(pose, dtype=np.float64)
    n = len(pose)
    ok = np.all(np.isfinite(pose), axis=1) & (pose[:, 2] > 0 if n else True)
    if lost is not None:
        ok &= ~np.asarray(lost, dtype=bool)
    roll, scale = np.zeros(n), np.ones(n)
    if not ok.any():
        return roll, scale
    first = int(np.argmax(ok))
    r0, s0 = pose[first, 3], pose[first, 2]
    cur_r, cur_s = 0.0, 1.0
    for t in range(n):
        if ok[t]:
            cur_r, cur_s = pose[t, 3] - r0, pose[t, 2] / s0
        roll[t], scale[t] = cur_r, cur_s
    return roll, scale


# ----------------------------------------------------------------- 2D drawing


def _faded(img):
    """A lost frame's drawing: the same image, faded towards the white ground."""
    return (255.0 - 0.35 * (255.0 - img.astype(np.float64))).round().astype(np.uint8)


class _Canvas2D:
    """Sketches drawn by the tracker's renderer, the canvas scaled by `scale`."""

    def __init__(self, character, scale=1.0):
        w, h = character.canvas
        self.size = (max(2, round(w * scale)), max(2, round(h * scale)))
        self.character = character
        self.module = _tracker_module()

    def draw(self, pts, grey=False):
        """RGB image (H, W, 3) uint8 of the strokes through `pts`."""
        c = self.character
        img = self.module.draw_strokes(
            c.strokes, np.asarray(pts, dtype=np.float64)[:, :2], tuple(map(float, c.canvas)), size=self.size, margin=0.0
        )
        return _faded(img) if grey else img

    def close(self):
        pass


def _loaded(mt, character, eigenvalues=None):
    """`character` as the tracker's module holds it, ready to imitate and draw."""
    # The tracker takes characters from files (its reader checks them as it does
    # for `tracker track`), so the one in memory goes through a scratch copy.
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "character.json"
        _formats.get("write_character")(path, character)
        try:
            return mt.Character.from_file(
                path, eigenvalues=None if eigenvalues is None else np.asarray(eigenvalues, dtype=np.float64)
            )
        except (ValueError, OSError) as exc:
            raise ModelerError(str(exc).replace(str(path), f"character {character.name!r}")) from None


def _frames_tracked(character, e, success, pose, eigenvalues):
    """The track's frames of a character (2D or 3D), imitated and drawn by the
    tracker: the picture `tracker track --video-out` and the viewer make."""
    mt = _tracker_module()
    drawn = _loaded(mt, character, eigenvalues)
    w, h = character.canvas
    size = (max(2, round(w)), max(2, round(h)))
    e = np.asarray(e, dtype=np.float64)
    ok = np.all(np.isfinite(e), axis=1)
    if success is not None:
        ok &= np.asarray(success, dtype=bool)
    pose = None if pose is None else np.asarray(pose, dtype=np.float64)
    for t in range(len(e)):
        p = None if pose is None else dict(zip(("x", "y", "scale", "roll"), map(float, pose[t])))
        row = mt.TrackResult(e=e[t] if ok[t] else None, pose=p, success=bool(ok[t]))
        img = mt.render(drawn, row, size=size, margin=0.0)
        yield _faded(img) if not row.success else img


# ----------------------------------------------------------------- 3D drawing


class _Canvas3D:
    """A mesh drawn by the tracker's renderer (the fixed view, flat shading), the
    canvas scaled by `scale`, placed as the tracker places the rest mesh."""

    def __init__(self, character, scale=1.0):
        import dataclasses

        w, h = character.canvas
        self.size = (max(16, round(w * scale)), max(16, round(h * scale)))
        mt = _tracker_module()
        rest = np.asarray(
            character.sketch("mean").landmarks if _has_slot(character, "mean") else character.imitation.mean,
            dtype=np.float64,
        )
        m = int(character.model.m)
        # The tracker loads a character with its imitation, whose mean places the
        # view; one that stays at rest is all a sheet needs, so sketches without an
        # imitation yet draw too, and every slot in the same place.
        still = _formats.get("Imitation")(rest, np.zeros((m,) + rest.shape), np.zeros(m))
        self.drawn = _loaded(mt, dataclasses.replace(character, imitation=still))

    def draw(self, verts, grey=False):
        """RGB image (H, W, 3) uint8 of the mesh at `verts` (the file's, y up)."""
        img = self.drawn.render_shape(verts, size=self.size, margin=0.0, file_axes=True)
        return _faded(img) if grey else img

    def close(self):
        pass


def _canvas(character, scale=1.0):
    if character.dims == 2:
        return _Canvas2D(character, scale)
    return _Canvas3D(character, scale)


def _has_slot(character, slot):
    return any(s.slot == slot for s in character.sketches)


# -------------------------------------------------------------------- outputs


def _write_png(path, rgb):
    import cv2

    if not cv2.imwrite(str(path), np.ascontiguousarray(rgb[:, :, ::-1])):
        raise ModelerError(f"{path}: cannot write the image")


def _label(img, text):
    import cv2

    strip = np.full((22, img.shape[1], 3), 255, dtype=np.uint8)
    cv2.putText(strip, text, (6, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (40, 40, 40), 1, cv2.LINE_AA)
    return np.vstack([strip, img])


def render_shape(character, shape, grey=False, scale=1.0):
    """One image of the character in `shape` (its landmarks / vertices).

    Returns
    -------
    (H, W, 3) uint8 ndarray
        The canvas size times `scale`.

    Examples
    --------
    >>> import numpy as np, mimic_formats as mf
    >>> ch = mf.Character("line", 2, (40.0, 30.0), mf.ModelRef("m.npz", 0,
    ...     "paper38", np.zeros(0)), ["a", "b"], [mf.Stroke([0, 1], width=3.0)],
    ...     [mf.Sketch("mean", np.array([[5.0, 5.0], [35.0, 25.0]]))])
    >>> img = render_shape(ch, ch.sketch("mean").landmarks)
    >>> img.shape, bool((img < 128).any())
    ((30, 40, 3), True)
    """
    cv = _canvas(character, scale)
    try:
        return cv.draw(np.asarray(shape, dtype=np.float64), grey)
    finally:
        cv.close()


def render_sheet(character, path):
    """A PNG sheet of the 2m+1 slots: one row per mode, ``-k | mean | +k``.

    Slots the file lacks are left blank.  Each panel is the canvas scaled so
    that its longer side is `SHEET_PANEL` pixels.

    Returns
    -------
    (H, W) tuple
        The sheet's size.

    Examples
    --------
    >>> import os, tempfile, numpy as np, mimic_formats as mf
    >>> ch = mf.Character("line", 2, (40.0, 30.0), mf.ModelRef("m.npz", 0,
    ...     "paper38", np.zeros(0)), ["a", "b"], [mf.Stroke([0, 1])],
    ...     [mf.Sketch("mean", np.array([[5.0, 5.0], [35.0, 25.0]]))])
    >>> render_sheet(ch, os.path.join(tempfile.mkdtemp(), "s.png"))
    (262, 320)
    """
    w, h = character.canvas
    scale = SHEET_PANEL / max(w, h)
    m = int(character.model.m)
    cv = _canvas(character, scale)
    try:
        blank = None
        panels = {}
        for s in character.sketches:
            panels[s.slot] = cv.draw(np.asarray(s.landmarks, dtype=np.float64))
            blank = np.full_like(panels[s.slot], 255) if blank is None else blank
    finally:
        cv.close()
    if blank is None:
        raise ModelerError("character: has no sketches to draw")
    get = lambda slot: panels.get(slot, blank)
    rows = []
    sep = np.full((blank.shape[0] + 22, 4, 3), 200, dtype=np.uint8)
    if m == 0:
        rows.append(_label(get("mean"), "mean"))
    for k in range(1, m + 1):
        cells = [
            _label(get(f"-{k}"), f"-{k}  (e{k} = -3 sigma)"),
            _label(get("mean"), "mean"),
            _label(get(f"+{k}"), f"+{k}  (e{k} = +3 sigma)"),
        ]
        rows.append(np.hstack([cells[0], sep, cells[1], sep, cells[2]]))
        rows.append(np.full((4, rows[-1].shape[1], 3), 200, dtype=np.uint8))
    if m:
        rows.pop()
    sheet = np.vstack(rows)
    _write_png(path, sheet)
    return sheet.shape[:2]


def render_track(character, e, out, success=None, pose=None, eigenvalues=None, fps=25.0, progress=None):
    """Frames of the character driven by a track's expression vectors.

    Parameters
    ----------
    character : mimic_formats.Character
    e : (F, m) array_like
        One row per frame (NaN: lost).
    out : path-like
        A folder (created) for ``frame_000000.png`` …, or a file ending in
        ``.mp4`` (OpenCV, ``mp4v``).
    success : (F,) bool array_like, optional
    pose : (F, 4) array_like, optional
        The track's pose columns: roll and scale relative to the first row
        turn and scale the drawing about the canvas centre.
    eigenvalues : (m,) array_like, optional
        The face model's ``λ`` (default: the character's own copy).
    fps : float
        For MP4 output.
    progress : callable, optional
        Called as ``progress(frames_done)`` after each frame.

    Returns
    -------
    int
        Frames written.

    Examples
    --------
    >>> import os, tempfile, numpy as np, mimic_formats as mf
    >>> imi = mf.Imitation(np.array([[5.0, 5.0], [35.0, 25.0]]),
    ...                    np.array([[[0.0, 0.0], [0.0, -1.0]]]), np.array([3.0]))
    >>> ch = mf.Character("line", 2, (40.0, 30.0), mf.ModelRef("m.npz", 1,
    ...     "paper38", np.array([1.0])), ["a", "b"], [mf.Stroke([0, 1])],
    ...     [mf.Sketch(s, np.zeros((2, 2))) for s in ("mean", "+1", "-1")],
    ...     None, imi)
    >>> d = tempfile.mkdtemp()
    >>> render_track(ch, [[0.0], [1.0], [np.nan]], d)
    3
    >>> sorted(os.listdir(d))[0]
    'frame_000000.png'
    """
    e = _checked_e(character, e)
    out = Path(out)
    mp4 = out.suffix.lower() == ".mp4"
    if not mp4:
        out.mkdir(parents=True, exist_ok=True)
    frames = _frames_tracked(character, e, success, pose, eigenvalues)
    writer = None
    n = 0
    try:
        for t, img in enumerate(frames):
            n += 1
            if progress is not None:
                progress(n)
            if mp4:
                import cv2

                if writer is None:
                    hh, ww = img.shape[0] // 2 * 2, img.shape[1] // 2 * 2
                    writer = cv2.VideoWriter(str(out), cv2.VideoWriter_fourcc(*"mp4v"), float(fps), (ww, hh))
                    if not writer.isOpened():
                        raise ModelerError(f"{out}: cannot open an MP4 writer")
                writer.write(np.ascontiguousarray(img[:hh, :ww, ::-1]))
            else:
                _write_png(out / f"frame_{t:06d}.png", img)
    finally:
        frames.close()
        if writer is not None:
            writer.release()
    return n
