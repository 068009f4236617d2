"""`tracker track --osc`: FaceOSC-compatible OSC bundles (formats/SPEC.md, "OSC
output") received by python-osc's own server, checked address by address and type
by type, and value by value against the track CSV of the same run; and tracking
that does not wait for a receiver that is not there."""

import json
import re
import socket
import subprocess
import threading
import time
from pathlib import Path

import mimic_tracker as mt
import numpy as np
import pytest
from mimic_formats import read_track
from pythonosc.dispatcher import Dispatcher
from pythonosc.osc_bundle import OscBundle
from pythonosc.osc_server import ThreadingOSCUDPServer
from pythonosc.parsing.osc_types import get_string

# The fixtures and helpers of the Python module's tests: the same synthetic face
# sequence (and its frames on disk), its enrollment, and the tracker binary.
from test_python_module import CHARACTER, MODEL, enrollment, moving_face, tracker_binary, write_frames  # noqa: F401

ROOT = Path(__file__).resolve().parents[1]
FRAMES = 8


def spec_gestures():
    """FaceOSC's gestures as the SPEC's table of the OSC output gives them, in
    its order: (address, i, j) for each row `|Pi − Pj| / scale`."""
    text = (ROOT / "formats" / "SPEC.md").read_text(encoding="utf-8")
    rows = re.findall(r"^\| `(/gesture/[a-z/]+)` \| `f` \| \\\|P(\d+) − P(\d+)\\\| / scale \|$", text, re.MULTILINE)
    assert len(rows) == 8, rows
    return [(address, int(i), int(j)) for address, i, j in rows]


GESTURES = spec_gestures()


class Recorder(Dispatcher):
    """Keeps every datagram the server takes in, whole, in arrival order."""

    def __init__(self):
        super().__init__()
        self.datagrams = []
        self.lock = threading.Lock()

    def call_handlers_for_packet(self, data, client_address):
        with self.lock:
            self.datagrams.append(bytes(data))
        return super().call_handlers_for_packet(data, client_address)


def messages(datagram):
    """A bundle's messages as (address, type tags, values)."""
    assert OscBundle.dgram_is_bundle(datagram), datagram[:16]
    out = []
    for msg in OscBundle(datagram):
        address, at = get_string(msg.dgram, 0)
        tags, _ = get_string(msg.dgram, at)
        out.append((address, tags.lstrip(","), list(msg.params)))
    return out


def receive(run, port=0, expect=FRAMES):
    """Runs `run(port)` with a python-osc server listening on 127.0.0.1; the
    datagrams that arrived (waiting a little for `expect` of them), and what
    `run` returned."""
    recorder = Recorder()
    server = ThreadingOSCUDPServer(("127.0.0.1", port), recorder)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        result = run(server.server_address[1])
        deadline = time.monotonic() + 5.0
        while time.monotonic() < deadline and len(recorder.datagrams) < expect:
            time.sleep(0.02)
        time.sleep(0.1)
    finally:
        server.shutdown()
        server.server_close()
    return recorder.datagrams, result


def track(frames, enrolled, *extra):
    return subprocess.run(
        [
            str(tracker_binary()),
            "track",
            str(frames),
            "--enrollment",
            str(enrolled),
            "--no-fit",
            "--model",
            str(MODEL),
            "--threads",
            "1",
            "-q",
            *extra,
        ],
        capture_output=True,
        text=True,
        check=False,
        timeout=300,
    )


def locator(scheme):
    """The SPEC's rules from iBUG-68 points to a scheme's, written again here:
    `where(i)` and `centre(set)` give the scheme indices to average."""
    corr = [sorted(set(p["ibug68"])) if p.get("ibug68") else None for p in scheme["points"]]

    def exact(s):
        s = sorted(s)
        hits = [k for k, c in enumerate(corr) if c == s]
        return hits[0] if hits else None

    def where(i):
        if exact([i]) is not None:
            return [exact([i])]
        containing = sorted((len(c), k) for k, c in enumerate(corr) if c and i in c)
        if containing:
            return [containing[0][1]]
        a, b = exact([i - 1]), exact([i + 1])
        assert a is not None and b is not None, i
        return [a, b]

    def centre(s):
        if exact(s) is not None:
            return [exact(s)]
        return [exact([i]) for i in s]

    return where, centre


def faceosc_from_points(points, where, centre):
    """Pose and gestures by the SPEC's formulas, from one row of tracked points."""

    def at(idx):
        return points[idx].mean(axis=0)

    r, l = at(centre(range(36, 42))), at(centre(range(42, 48)))
    dx, dy = l - r
    scale = np.hypot(dx, dy) / 17.42
    roll = np.arctan2(dy, dx)
    position = (r + l) / 2 + 10.83 * scale * np.array([-np.sin(roll), np.cos(roll)])
    gestures = {a: np.linalg.norm(at(where(i)) - at(where(j))) / scale for a, i, j in GESTURES}
    return position, scale, roll, gestures


def close(got, want, what, rel=2e-6, abs_=1e-5):
    """OSC floats are float32; the track's are float64."""
    got, want = np.asarray(got, float), np.asarray(want, float)
    assert got.shape == want.shape, f"{what}: {got.shape} vs {want.shape}"
    assert np.allclose(got, want, rtol=rel, atol=abs_), f"{what}: {got} vs {want}"


def test_every_address_arrives_with_faceosc_s_types_and_the_track_s_values(tmp_path, enrollment):  # noqa: F811
    frames = write_frames(tmp_path / "frames", FRAMES)
    csv = tmp_path / "t.csv"
    datagrams, run = receive(
        lambda port: track(
            frames, enrollment, "-o", str(csv), "--character", str(CHARACTER), "--osc", f"udp://127.0.0.1:{port}"
        )
    )
    assert run.returncode == 0, run.stderr
    assert f"{FRAMES} OSC bundles sent to 127.0.0.1:" in run.stderr, run.stderr
    t = read_track(csv)
    assert len(t) == FRAMES and t.success.all()
    # One bundle per frame, in order (loopback keeps them all).
    assert len(datagrams) == FRAMES
    scheme = json.loads((ROOT / "formats/schemes/paper38.json").read_text())
    where, centre = locator(scheme)
    character = mt.Character.from_file(CHARACTER, MODEL)
    landmarks = character.rest_shape.shape[0]
    want_types = (
        [("/found", "i"), ("/pose/position", "ff"), ("/pose/scale", "f"), ("/pose/orientation", "fff")]
        + [(a, "f") for a, _, _ in GESTURES]
        + [("/raw", "f" * 2 * t.n), ("/mimic/e", "f" * t.m), ("/mimic/confidence", "f")]
        + [("/mimic/character", "f" * 2 * landmarks)]
    )
    mouths = []
    for k, datagram in enumerate(datagrams):
        got = messages(datagram)
        assert [(a, tags) for a, tags, _ in got] == want_types, f"frame {k}"
        v = {a: values for a, _, values in got}
        assert v["/found"] == [1]
        close(v["/raw"], t.points[k].reshape(-1), f"frame {k} /raw")
        close(v["/mimic/e"], t.e[k], f"frame {k} /mimic/e")
        close(v["/mimic/confidence"], [t.confidence[k]], f"frame {k} /mimic/confidence")
        position, scale, roll, gestures = faceosc_from_points(t.points[k], where, centre)
        close(v["/pose/position"], position, f"frame {k} /pose/position", abs_=1e-3)
        close(v["/pose/scale"], [scale], f"frame {k} /pose/scale")
        close(v["/pose/orientation"], [0.0, 0.0, roll], f"frame {k} /pose/orientation")
        for a, value in gestures.items():
            close(v[a], [value], f"frame {k} {a}", rel=1e-5)
        # The character as `modeler render` draws this track row: same e, same pose.
        row = mt.TrackResult(e=t.e[k], pose=dict(zip(("x", "y", "scale", "roll"), t.pose[k])))
        close(v["/mimic/character"], character.update(row).reshape(-1), f"frame {k} /mimic/character", abs_=1e-3)
        mouths.append(v["/gesture/mouth/height"][0])
    # FaceOSC's units: a face of about its mean's proportions reads near its numbers.
    widths = [messages(d)[4][2][0] for d in datagrams]
    assert 10 < np.mean(widths) < 20, widths
    # The synthetic mouth opens over the clip, and the gesture follows the drawn one.
    truth = []
    for k in range(FRAMES):
        p = moving_face(k)[1]
        truth.append(np.linalg.norm(p[36] - p[37]) / np.linalg.norm(p[17] - p[22]))
    assert np.corrcoef(mouths, truth)[0, 1] > 0.9, (mouths, truth)


def test_port_8338_when_the_address_has_none(tmp_path, enrollment):  # noqa: F811
    frames = write_frames(tmp_path / "frames", 2)
    try:
        datagrams, run = receive(
            lambda _port: track(frames, enrollment, "--osc", "udp://127.0.0.1"), port=8338, expect=2
        )
    except OSError as e:
        pytest.skip(f"port 8338 is taken here: {e}")
    assert run.returncode == 0, run.stderr
    assert "2 OSC bundles sent to 127.0.0.1:8338" in run.stderr, run.stderr
    assert len(datagrams) == 2 and messages(datagrams[0])[0] == ("/found", "i", [1])


def test_nobody_listening_does_not_stall_tracking(tmp_path, enrollment):  # noqa: F811
    frames = write_frames(tmp_path / "frames", FRAMES)
    # A port that was free a moment ago: nothing listens there.
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    csv = tmp_path / "t.csv"
    started = time.monotonic()
    run = track(frames, enrollment, "-o", str(csv), "--osc", f"udp://127.0.0.1:{port}")
    took = time.monotonic() - started
    assert run.returncode == 0, run.stderr
    assert len(read_track(csv)) == FRAMES
    # Every bundle was tried; those the kernel refused are counted, not raised.
    line = next(x for x in run.stderr.splitlines() if "OSC bundles sent" in x)
    sent = int(line.split()[0])
    dropped = int(line.split("(")[1].split()[0]) if "could not go" in line else 0
    assert sent + dropped == FRAMES, line
    assert took < 120, took


def test_a_bad_osc_address_is_one_clear_line(tmp_path, enrollment):  # noqa: F811
    frames = write_frames(tmp_path / "frames", 1)
    for address, expected in [
        ("tcp://127.0.0.1:9000", "--osc tcp://127.0.0.1:9000: expected udp://HOST[:PORT]"),
        ("udp://127.0.0.1:port", "--osc udp://127.0.0.1:port: expected udp://HOST[:PORT]"),
    ]:
        run = track(frames, enrollment, "--osc", address)
        assert run.returncode != 0
        lines = run.stderr.strip().splitlines()
        assert len(lines) == 1 and expected in lines[0], run.stderr
