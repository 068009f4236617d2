"""The Python module built from the tracker crate (python/, `mimic_tracker`):
tracking synthetic faces whose points are known, errors, rendering (against the
`tracker` binary's own side-by-side video), and the README's example."""

import os
import re
import subprocess
from pathlib import Path

import mimic_tracker as mt
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
ASSETS = ROOT / "assets" / "default"
MODEL = ASSETS / "model.npz"
CHARACTER = ASSETS / "character.json"


def moving_face(k, seed=3):
    """Frame k of a short synthetic sequence: the face drifts, the mouth opens."""
    t = 0.1 * k
    return mt.synthetic_face(
        256,
        256,
        center=(128 + 12 * np.sin(0.9 * t), 110 + 6 * np.sin(0.7 * t)),
        eye_distance=80 + 5 * np.sin(0.5 * t),
        roll=0.1 * np.sin(0.6 * t),
        mouth_open=0.06 * (0.5 + 0.5 * np.sin(1.3 * t)),
        seed=seed,
    )


def nme(points, truth):
    """Mean point error over the width of the true face."""
    width = np.ptp(truth[:, 0])
    return float(np.mean(np.linalg.norm(points - truth, axis=1)) / width)


@pytest.fixture(scope="module")
def enrollment(tmp_path_factory):
    path = tmp_path_factory.mktemp("enroll") / "face.npz"
    frame, points = moving_face(0)
    mt.enroll(frame, points, path, person="synthetic")
    return path


def test_tracks_a_synthetic_face_near_the_truth(enrollment):
    tracker = mt.Tracker.from_files(enrollment, MODEL, fit=False)
    assert len(tracker.scheme) == 38 and tracker.scheme_name == "paper38"
    m = tracker.model["m"]
    assert m > 0 and tracker.model["sigmas"].shape == (m,)
    errors = []
    for k in range(12):
        frame, truth = moving_face(k)
        r = tracker.track(frame)
        assert r.success, f"frame {k}: lost (confidence {r.confidence})"
        assert r.mode == "tracked" and 0.0 <= r.confidence <= 1.0
        assert r.points.shape == (38, 2) and r.points.dtype == np.float64
        assert r.e.shape == (m,) and np.all(np.isfinite(r.e))
        assert set(r.pose) == {"x", "y", "scale", "roll"}
        errors.append(nme(r.points, truth))
    assert np.mean(errors) < 0.03, errors
    # The head's pose follows the face: its centre is near the drawn face's.
    assert abs(r.pose["x"] - truth[:, 0].mean()) < 15 and abs(r.pose["y"] - truth[:, 1].mean()) < 25


def test_the_whole_grid_searches_more_jets_for_the_same_face(enrollment):
    anchored = mt.Tracker.from_files(enrollment, MODEL, fit=False)
    whole = mt.Tracker.from_files(enrollment, MODEL, fit=False, whole_grid=True)
    jets = {"anchored": 0, "whole": 0}
    for k in range(1, 16):
        frame, truth = moving_face(k)
        for name, tracker in (("anchored", anchored), ("whole", whole)):
            r = tracker.track(frame)
            assert r.success and nme(r.points, truth) < 0.03, (name, k)
            if k > 1:  # after the first frame's search until the face settles
                jets[name] += r.jets_searched
    assert jets["anchored"] < 0.9 * jets["whole"], jets


def test_grey_frames_and_strided_views_track_too(enrollment):
    tracker = mt.Tracker.from_files(enrollment, model=False, fit=False)
    assert tracker.model is None
    frame, truth = moving_face(2)
    grey = np.ascontiguousarray(frame.mean(axis=2).astype(np.uint8))
    r = tracker.track(grey)
    assert r.success and r.e is None and nme(r.points, truth) < 0.05
    tracker.reset()
    wide = np.zeros((256, 512, 3), np.uint8)
    wide[:, ::2] = frame
    r = tracker.track(wide[:, ::2])  # a strided view, not contiguous
    assert r.success and nme(r.points, truth) < 0.05


def test_the_automatic_front_end_needs_no_enrollment():
    tracker = mt.Tracker.from_files()
    frame, _ = moving_face(0)
    r = tracker.track(frame)
    assert r.mode in ("lost", "fitted", "tracked")
    assert r.points.shape == (len(tracker.scheme), 2)
    assert tracker.e_origin in ("model", "enrolled")


def test_bad_files_and_arrays_raise_one_clear_error(tmp_path, enrollment):
    with pytest.raises(FileNotFoundError, match=r"nothere\.npz: enrollment: no such file"):
        mt.Tracker.from_files(tmp_path / "nothere.npz")
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip")
    with pytest.raises(ValueError, match=re.escape(str(bad))):
        mt.Tracker.from_files(bad, fit=False)
    with pytest.raises(ValueError, match="model: expected a path"):
        mt.Tracker.from_files(enrollment, model=True)
    with pytest.raises(ValueError, match="needs the person's --enrollment"):
        mt.Tracker.from_files(fit=False)
    with pytest.raises(ValueError, match="face: expected 'largest' or 'center'"):
        mt.Tracker.from_files(enrollment, face="left")
    tracker = mt.Tracker.from_files(enrollment, fit=False)
    with pytest.raises(ValueError, match=r"frame: expected an HxWx3 uint8 array.*float64"):
        tracker.track(np.zeros((64, 64, 3)))
    with pytest.raises(ValueError, match="too small"):
        tracker.track(np.zeros((8, 8, 3), np.uint8))
    with pytest.raises(ValueError, match="points: expected 38 points"):
        tracker.init(np.zeros((5, 2)))
    with pytest.raises(FileNotFoundError, match="character: no such file"):
        mt.Character.from_file(tmp_path / "none.json")
    wrong_m = tmp_path / "wrong_m.json"
    wrong_m.write_text(CHARACTER.read_text())
    with pytest.raises(ValueError, match=r"model\.m: drawn for a model with m = \d+"):
        mt.Character.from_file(wrong_m, eigenvalues=[1.0])
    with pytest.raises(ValueError, match=r"pose: expected a number at key 'scale'"):
        mt.TrackResult(e=[0.0], pose={"x": 1, "y": 2})


def test_render_draws_the_character_and_follows_e(enrollment):
    tracker = mt.Tracker.from_files(enrollment, MODEL, fit=False)
    character = mt.Character.from_file(CHARACTER, MODEL)
    assert character.dims == 2 and character.shape.shape == character.rest_shape.shape
    images = []
    for k in (0, 8):
        images.append(mt.render(character, tracker.track(moving_face(k)[0]), size=(200, 150)))
    for img in images:
        assert img.shape == (150, 200, 3) and img.dtype == np.uint8
        assert int(np.sum(np.any(img < 200, axis=2))) > 300  # drawn, not blank
    assert not np.array_equal(images[0], images[1])  # the mouth opened
    # By hand, as from a track file's row: e = 0 at the first pose is the rest shape.
    still = mt.Character.from_file(CHARACTER, MODEL)
    row = mt.TrackResult(e=np.zeros(tracker.model["m"]), pose={"x": 100, "y": 100, "scale": 50, "roll": 0})
    np.testing.assert_allclose(still.update(row), still.rest_shape, atol=1e-9)


def test_draw_strokes_draws_sketches_without_an_imitation():
    strokes = [{"points": [0, 1, 2], "width": 3.0, "color": "#102030"}]
    img = mt.draw_strokes(strokes, [[5, 5], [20, 25], [35, 5]], (40, 30))
    assert img.shape == (30, 40, 3)
    assert img[5, 5].tolist() != [255, 255, 255] and img[28, 2].tolist() == [255, 255, 255]
    with pytest.raises(ValueError, match=r"strokes\[0\]\.color"):
        mt.draw_strokes([{"points": [0, 1], "color": "red"}], [[0, 0], [1, 1]], (4, 4))
    with pytest.raises(ValueError, match="shape: expected at least 3 landmarks"):
        mt.draw_strokes(strokes, [[0, 0]], (40, 30))


def tracker_binary():
    built = [p for p in (ROOT / "target/release/tracker", ROOT / "target/debug/tracker") if p.exists()]
    if not built:
        pytest.skip("no tracker binary built yet (cargo build -p mimic-tracker)")
    return max(built, key=lambda p: p.stat().st_mtime)


def write_frames(folder, count):
    """`count` frames of the moving face as PNG files 0000.png, 0001.png, ... in a new `folder`."""
    import cv2

    folder.mkdir()
    for k in range(count):
        cv2.imwrite(str(folder / f"{k:04d}.png"), moving_face(k)[0][:, :, ::-1])
    return folder


def track_frames(frames, enrollment, *extra):
    """`tracker track FRAMES` with the enrollment and the default model, no fit, quiet, `extra` arguments too;
    it must succeed."""
    run = subprocess.run(
        [str(tracker_binary()), "track", str(frames), "--enrollment", str(enrollment), "--no-fit"]
        + ["--model", str(MODEL), *map(str, extra), "-q"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert run.returncode == 0, run.stderr


def test_render_matches_the_tracker_binarys_video_out(tmp_path, enrollment):
    import cv2

    video = tmp_path / "side.y4m"
    track_frames(write_frames(tmp_path / "frames", 6), enrollment, "--character", CHARACTER, "--video-out", video)
    tracker = mt.Tracker.from_files(enrollment, MODEL, fit=False)
    character = mt.Character.from_file(CHARACTER, MODEL)
    cap = cv2.VideoCapture(str(video))
    compared = 0
    for k in range(6):
        ok, side = cap.read()
        assert ok, f"frame {k} of {video}"
        ours = mt.render(character, tracker.track(moving_face(k)[0]), size=(256, 256))
        theirs = cv2.cvtColor(side[:, 256:], cv2.COLOR_BGR2GRAY).astype(float)
        mine = cv2.cvtColor(ours, cv2.COLOR_RGB2GRAY).astype(float)
        # The video went through 4:2:0 YUV: grey levels agree to a few units, and
        # the drawn pixels are the same ones.
        assert np.mean(np.abs(theirs - mine)) < 3.0
        a, b = theirs < 160, mine < 160
        assert (a & b).sum() / max(1, (a | b).sum()) > 0.85
        compared += 1
    cap.release()
    assert compared == 6


def test_modeler_render_draws_a_track_as_the_live_tracker_does(tmp_path, enrollment):
    """A track file rendered by `modeler render` is the character the tracker
    drew live, frame by frame (same curves, imitation and head-pose transfer)."""
    import cv2

    from modeler.cli import main

    track = tmp_path / "t.csv"
    track_frames(write_frames(tmp_path / "frames", 5), enrollment, "-o", track)
    rc = main(["render", str(CHARACTER), "--track", str(track), "--model", str(MODEL), "-o", str(tmp_path / "drawn")])
    assert rc == 0
    drawn = sorted((tmp_path / "drawn").glob("*.png"))
    assert len(drawn) == 5
    tracker = mt.Tracker.from_files(enrollment, MODEL, fit=False)
    character = mt.Character.from_file(CHARACTER, MODEL)
    for k, path in enumerate(drawn):
        live = mt.render(character, tracker.track(moving_face(k)[0]), size=(400, 480), margin=0.0)
        rendered = cv2.imread(str(path))[:, :, ::-1]
        # The same pixels (the track file's decimals of e and the pose change none
        # here); another frame differs by several grey levels on average.
        assert np.mean(np.abs(rendered.astype(float) - live)) < 0.05, path.name


def test_the_module_tracks_the_synthetic_sequence_to_the_binarys_points(tmp_path, enrollment):
    """One tracker behind both: `tracker track` on the frames and the module on the
    same pixels give the same points, confidences and e, to the last bit (the track
    CSV writes shortest round-trip decimals)."""
    from mimic_formats import read_track

    track = tmp_path / "t.csv"
    track_frames(write_frames(tmp_path / "frames", 8), enrollment, "-o", track, "--threads", 1)
    binary = read_track(track)
    tracker = mt.Tracker.from_files(enrollment, MODEL, fit=False)
    assert binary.points.shape == (8, 38, 2)
    for k in range(8):
        r = tracker.track(moving_face(k)[0])
        assert bool(binary.success[k]) == r.success, k
        np.testing.assert_array_equal(binary.points[k], r.points, err_msg=f"frame {k}")
        np.testing.assert_array_equal(binary.e[k], r.e, err_msg=f"frame {k}")
        assert binary.confidence[k] == np.float32(r.confidence), k


def test_threads_track_the_same_points(enrollment):
    one = mt.Tracker.from_files(enrollment, MODEL, fit=False)
    two = mt.Tracker.from_files(enrollment, MODEL, fit=False, threads=2)
    for k in range(5):
        frame = moving_face(k)[0]
        np.testing.assert_array_equal(one.track(frame).points, two.track(frame).points)
    with pytest.raises(ValueError, match="threads: expected 1 or more"):
        mt.Tracker.from_files(enrollment, MODEL, fit=False, threads=0)


def test_frames_ahead_are_used_when_the_next_frame_is_given(enrollment):
    """`track(frame, next)` on two threads makes the next frame's jets beside this
    one's search: the next call, given those pixels (another array of them
    too), uses them and tracks the face as one thread does; other pixels do not."""
    one = mt.Tracker.from_files(enrollment, MODEL, fit=False)
    two = mt.Tracker.from_files(enrollment, MODEL, fit=False, threads=2)
    faces = [moving_face(k) for k in range(8)]
    frames = [f for f, _ in faces]
    used, e_one, e_two = [], [], []
    for k, (frame, truth) in enumerate(faces):
        a = one.track(frame)
        b = two.track(frame.copy(), frames[k + 1] if k + 1 < len(frames) else None)
        assert a.success and b.success, k
        e_one.append(nme(a.points, truth))
        e_two.append(nme(b.points, truth))
        used.append(b.ahead)
    # Frame 0 is found, frame 1 makes frame 2's jets, and so on.
    assert not used[0] and all(used[2:]), used
    assert np.mean(e_two) < 0.03 and np.mean(e_two) < np.mean(e_one) * 1.1 + 0.002, (e_one, e_two)
    # Promised frame 1, given frame 5: made again.
    two.track(frames[0], frames[1])
    assert not two.track(frames[5]).ahead
    # One thread makes nothing ahead.
    one.track(frames[0], frames[1])
    assert not one.track(frames[1]).ahead


def test_a_3d_character_is_one_picture_in_the_binary_the_module_and_the_modeler(tmp_path, enrollment):
    """A mesh character driven by one track: `tracker track --video-out`,
    `mimic_tracker.render` and `modeler render` draw it with the one renderer
    (tracker/src/render3d.rs), the y-up file made upright in one place."""
    import cv2
    import trimesh

    from modeler.cli import main

    trimesh.creation.icosphere(subdivisions=2, radius=1.0).export(tmp_path / "head.obj")
    c3 = tmp_path / "head.json"
    assert (
        main(["character3d", str(tmp_path / "head.obj"), "--model", str(MODEL), "--canvas", "256x256", "-o", str(c3)])
        == 0
    )
    video, track = tmp_path / "side.y4m", tmp_path / "t.csv"
    frames = write_frames(tmp_path / "frames", 5)
    track_frames(frames, enrollment, "--character", c3, "--video-out", video, "-o", track)
    assert main(["render", str(c3), "--track", str(track), "--model", str(MODEL), "-o", str(tmp_path / "drawn")]) == 0
    drawn = sorted((tmp_path / "drawn").glob("*.png"))
    assert len(drawn) == 5
    tracker = mt.Tracker.from_files(enrollment, MODEL, fit=False)
    character = mt.Character.from_file(c3, MODEL)
    assert character.dims == 3
    for_modeler = mt.Character.from_file(c3, MODEL)
    cap = cv2.VideoCapture(str(video))
    for k, path in enumerate(drawn):
        result = tracker.track(moving_face(k)[0])
        ours = mt.render(character, result, size=(256, 256))
        ok, side = cap.read()
        assert ok, f"frame {k} of {video}"
        theirs = cv2.cvtColor(side[:, 256:], cv2.COLOR_BGR2GRAY).astype(float)
        mine = cv2.cvtColor(ours, cv2.COLOR_RGB2GRAY).astype(float)
        # Through 4:2:0 YUV: grey levels agree to a few units; the mesh covers the
        # same pixels.
        assert np.mean(np.abs(theirs - mine)) < 3.0, k
        a, b = theirs < 200, mine < 200
        assert a.sum() > 500 and (a & b).sum() / max(1, (a | b).sum()) > 0.85, k
        # modeler render: the canvas-sized panel without a margin, as the live one.
        live = mt.render(for_modeler, result, size=(256, 256), margin=0.0)
        rendered = cv2.imread(str(path))[:, :, ::-1].astype(float)
        assert np.mean(np.abs(rendered - live)) < 0.05, path.name
    cap.release()


def test_the_default_head_imitates_and_animates_to_gltf(tmp_path, enrollment):
    """assets/default/head.json (a 3D character scripts/make_defaults makes) is
    drawn by the tracker as the face moves, and `modeler render … -o anim.glb`
    animates it, on a fresh clone."""
    import cv2
    import trimesh

    from modeler.cli import main

    head = ASSETS / "head.json"
    character = mt.Character.from_file(head, MODEL)
    assert character.dims == 3
    tracker = mt.Tracker.from_files(enrollment, MODEL, fit=False)
    frames = tmp_path / "frames"
    frames.mkdir()
    drawn = []
    for k in range(0, 25, 6):
        frame = moving_face(k)[0]
        cv2.imwrite(str(frames / f"{k:04d}.png"), frame[:, :, ::-1])
        drawn.append(mt.render(character, tracker.track(frame), size=(240, 240)).astype(float))
    cv2.imwrite(str(tmp_path / "head.png"), np.hstack(drawn).astype(np.uint8)[:, :, ::-1])
    assert all(np.sum(d.min(axis=2) < 200) > 3000 for d in drawn), "the head is drawn"
    # The mouth opens and closes in the sequence: the head's picture changes.
    assert max(np.mean(np.abs(d - drawn[0])) for d in drawn[1:]) > 0.5
    track = tmp_path / "t.csv"
    track_frames(frames, enrollment, "-o", track)
    assert main(["render", str(head), "--track", str(track), "--model", str(MODEL), "-o", str(tmp_path / "a.glb")]) == 0
    scene = trimesh.load(str(tmp_path / "a.glb"))
    geoms = list(scene.geometry.values()) if hasattr(scene, "geometry") else [scene]
    assert len(geoms) == 1 and len(geoms[0].vertices) == 642


def test_a_3d_slot_sheet_is_drawn_by_the_tracker(tmp_path):
    """`modeler render CHARACTER -o sheet.png` draws a mesh's slots with the
    tracker's renderer: the sheet's mean is the picture `mimic_tracker.render`
    (and so `tracker track --video-out` and the viewer) makes of the head at rest."""
    import cv2
    import mimic_formats as mf

    from modeler.cli import main
    from modeler.render import SHEET_PANEL

    head = ASSETS / "head.json"
    assert main(["render", str(head), "--model", str(MODEL), "-o", str(tmp_path / "sheet.png")]) == 0
    sheet = cv2.imread(str(tmp_path / "sheet.png"))[:, :, ::-1].astype(float)
    c = mf.read_character(head)
    w, h = c.canvas
    scale = SHEET_PANEL / max(w, h)
    pw, ph = max(16, round(w * scale)), max(16, round(h * scale))
    # Row 1: a label strip over -1 | mean | +1, 4-pixel rules between the cells.
    mean_cell = sheet[22 : 22 + ph, pw + 4 : 2 * pw + 4]
    character = mt.Character.from_file(head, MODEL)
    rest = mt.TrackResult(e=np.zeros(c.model.m), pose=None, success=True)
    live = mt.render(character, rest, size=(pw, ph), margin=0.0).astype(float)
    assert np.sum(live.min(axis=2) < 200) > 3000, "the head is drawn"
    assert np.mean(np.abs(mean_cell - live)) < 0.05
    # The ± cells are other pictures (the slots move the mesh).
    plus_cell = sheet[22 : 22 + ph, 2 * pw + 8 : 3 * pw + 8]
    assert np.mean(np.abs(plus_cell - live)) > 1.0


def readme_example():
    text = (ROOT / "README.md").read_text()
    section = text.split("\n## Python\n", 1)[1].split("\n## ", 1)[0]
    return re.search(r"```python\n(.*?)```", section, re.DOTALL).group(1)


def test_the_readme_example_runs(tmp_path, capsys):
    # It runs from the repository root (it names assets/default/…); here, from a
    # scratch folder that links to them, so that its outputs land there.
    (tmp_path / "assets").symlink_to(ROOT / "assets")
    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        # The README's own code, run as written: that is the point of the test.
        exec(compile(readme_example(), "README.md", "exec"), {})  # noqa: S102
    finally:
        os.chdir(cwd)
    out = capsys.readouterr().out.split()
    assert out[0] == "True" and "(38, 2)" in " ".join(out)


def test_a_shape_in_the_files_axes_is_turned_upright_by_the_module():
    """`render_shape(..., file_axes=True)` takes a mesh as the file has it (y up):
    the modeler's slot sheets draw the file's sketches with it, and the y flip
    lives in the tracker alone."""
    head = mt.Character.from_file(ASSETS / "head.json", MODEL)
    assert head.dims == 3
    from mimic_formats import read_character

    rest = np.asarray(read_character(ASSETS / "head.json").sketch("mean").landmarks, dtype=np.float64)
    as_file = head.render_shape(rest, size=(128, 128), file_axes=True)
    upright = head.render_shape(rest * np.array([1.0, -1.0, 1.0]), size=(128, 128))
    assert np.array_equal(as_file, upright)
    # A head is not the same upside down: the flag is not a no-op.
    upside_down = head.render_shape(rest, size=(128, 128))
    assert np.mean(np.abs(as_file.astype(float) - upside_down)) > 1.0
    # A 2D character's file axes are the tracker's.
    boy = mt.Character.from_file(ASSETS / "boy.json", MODEL)
    shape = np.asarray(read_character(ASSETS / "boy.json").sketch("mean").landmarks, dtype=np.float64)
    assert np.array_equal(boy.render_shape(shape, file_axes=True), boy.render_shape(shape))
