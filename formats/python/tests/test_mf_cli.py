"""The mimic-formats CLI: check, --same-as, convert."""

import subprocess
import sys

import mimic_formats as mf
import pytest
from mf_testpaths import INVALID, VALID
from mimic_formats.cli import main


def test_check_prints_summary(capsys):
    assert main(["check", str(VALID / "model_tiny6.npz")]) == 0
    out = capsys.readouterr().out
    assert out.count("\n") == 1 and "m=2" in out


def test_check_summarises_a_landmark_map(capsys, tmp_path):
    assert main(["check", str(VALID / "landmark_map_tiny6.npz")]) == 0
    out = capsys.readouterr().out
    assert out.strip().endswith(": landmark map, scheme tiny6, 6 points from toy.mesh.10 (K = 3), 4 training faces")
    out_file = tmp_path / "m.npz"
    assert main(["convert", str(VALID / "landmark_map_tiny6.npz"), str(out_file), "--kind", "landmark_map"]) == 0
    assert main(["check", str(out_file), "--same-as", str(VALID / "landmark_map_tiny6.npz")]) == 0
    assert main(["check", str(INVALID / "landmark_map_index_range.npz")]) == 1
    assert "field 'indices[4][1]'" in capsys.readouterr().err


def test_check_bad_file_exits_1_without_traceback(capsys):
    assert main(["check", str(INVALID / "packet_crc.bin")]) == 1
    cap = capsys.readouterr()
    assert cap.out == "" and "field 'crc'" in cap.err and "Traceback" not in cap.err


def test_check_kind_forced(capsys):
    assert main(["check", str(VALID / "scheme_tiny6.json"), "--kind", "points"]) == 1
    assert "field 'format'" in capsys.readouterr().err


def test_same_as(tmp_path, capsys):
    f = tmp_path / "t.csv"
    t = mf.read_track(VALID / "track_paper38.csv")
    mf.write_track(f, t)
    assert main(["check", str(f), "--same-as", str(VALID / "track_paper38.csv")]) == 0
    t.points[1, 7, 1] += 0.5
    mf.write_track(f, t)
    assert main(["check", str(f), "--same-as", str(VALID / "track_paper38.csv")]) == 1
    assert "points[1][7][1]" in capsys.readouterr().err
    # A tiny float difference is the same content.
    t.points[1, 7, 1] -= 0.5 - 1e-9
    mf.write_track(f, t)
    assert main(["check", str(f), "--same-as", str(VALID / "track_paper38.csv")]) == 0


def test_same_as_across_shape_formats(tmp_path):
    out = tmp_path / "face.json"
    assert main(["convert", str(VALID / "face38_crlf.pts"), str(out)]) == 0
    assert mf.infer_kind(out) == "points"
    assert main(["check", str(out), "--same-as", str(VALID / "face38_crlf.pts")]) == 0
    assert main(["check", str(VALID / "face68.pts"), "--same-as", str(out)]) == 1


@pytest.mark.parametrize("name", ["face38.ljson", "points_paper38.json"])
def test_convert_between_shape_formats(name, tmp_path):
    for ext in (".json", ".ljson"):
        out = tmp_path / ("out" + ext)
        assert main(["convert", str(VALID / name), str(out)]) == 0
        assert mf.first_difference(mf.read_any(VALID / name)[1].points, mf.read_any(out)[1].points) is None


def test_convert_not_placed_to_pts_fails(tmp_path, capsys):
    assert main(["convert", str(VALID / "points_paper38.json"), str(tmp_path / "x.pts")]) == 1
    assert "points[17]" in capsys.readouterr().err
    assert not (tmp_path / "x.pts").exists()


def test_python_m_entry_point():
    r = subprocess.run(
        [sys.executable, "-m", "mimic_formats", "check", str(VALID / "small.ref68.csv")], capture_output=True, text=True
    )
    assert r.returncode == 0 and "3 frames (2 found)" in r.stdout
