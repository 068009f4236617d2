"""Readers given random bytes or mutated vectors raise FormatError and nothing else."""

import os
import tempfile

import mimic_formats as mf
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mf_testpaths import VALID, valid_files
from mimic_formats import _check as C

# Modest: two shared cores run the whole suite.
FUZZ = settings(
    max_examples=int(os.environ.get("MIMIC_FUZZ_EXAMPLES", "60")),
    deadline=None,
    derandomize=not os.environ.get("MIMIC_FUZZ_EXAMPLES"),
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)

VECTORS = {p.name: (mf.read_any(p)[0], p.read_bytes()) for p in valid_files()}
_DIR = tempfile.mkdtemp(prefix="mimic-fuzz-")


def _try(name: str, kind: str, data: bytes) -> None:
    path = os.path.join(_DIR, name)
    with open(path, "wb") as f:
        f.write(data)
    try:
        mf.read_any(path, kind)
    except mf.FormatError:
        pass


@st.composite
def mutated(draw, base: bytes):
    data = bytearray(base)
    for _ in range(draw(st.integers(1, 4))):
        op = draw(st.sampled_from(["flip", "truncate", "delete", "insert", "byte"]))
        if not data:
            break
        i = draw(st.integers(0, len(data) - 1))
        if op == "flip":
            data[i] ^= 1 << draw(st.integers(0, 7))
        elif op == "truncate":
            del data[i:]
        elif op == "delete":
            del data[i : i + draw(st.integers(1, 16))]
        elif op == "insert":
            data[i:i] = draw(st.binary(min_size=1, max_size=8))
        else:
            data[i] = draw(st.sampled_from(b'0123456789.,-e"[]{}:n \n\r#'))
    return bytes(data)


@pytest.mark.parametrize("name", sorted(VECTORS))
def test_mutations_of_valid_vectors(name):
    kind, base = VECTORS[name]

    @FUZZ
    @given(mutated(base))
    def run(data):
        _try(name, kind, data)

    run()


@pytest.mark.parametrize("kind", mf.KINDS)
def test_random_bytes(kind):
    ext = {
        "scheme": ".json",
        "points": ".json",
        "pts": ".pts",
        "ljson": ".ljson",
        "enrollment": ".npz",
        "samples": ".json",
        "model": ".npz",
        "landmark_map": ".npz",
        "character": ".json",
        "track": ".csv",
        "packet": ".bin",
        "ref68": ".csv",
    }[kind]

    @FUZZ
    @given(st.binary(max_size=600))
    def run(data):
        _try("random" + ext, kind, data)

    run()


_MAP_ARRAYS = C.load_npz(VALID / "landmark_map_tiny6.npz")


@FUZZ
@given(
    st.integers(1, 4),
    st.integers(-2, 40),
    st.integers(-2, 4),
    st.booleans(),
    st.lists(st.tuples(st.integers(-3, 45), st.floats(-2, 2)), min_size=24, max_size=24),
    st.sampled_from(["i8", "i4", "u2", "f8"]),
)
def test_landmark_map_random_arrays(k, source_points, sample_count, normalise, cells, index_dtype):
    """The reader accepts exactly the maps whose indices are in range and rows sum to 1; the rest name a field."""
    ix = np.array([c[0] for c in cells[: 6 * k]]).reshape(6, k)
    w = np.array([c[1] for c in cells[: 6 * k]]).reshape(6, k)
    if normalise:
        w[:, 0] = 1.0 - w[:, 1:].sum(axis=1)
        ix = ix % max(source_points, 1)
    if index_dtype == "u2":
        ix = np.abs(ix)
    arrs = {
        **_MAP_ARRAYS,
        "indices": ix.astype(index_dtype),
        "weights": w,
        "source_points": np.array(source_points, dtype=np.int64),
        "sample_count": np.array(sample_count, dtype=np.int64),
    }
    del arrs["sample_ids"]
    path = os.path.join(_DIR, "map.npz")
    with open(path, "wb") as f:
        f.write(C.npz_bytes(arrs))
    ok = (
        index_dtype != "f8"
        and source_points >= 1
        and sample_count >= 0
        and bool(np.all((ix >= 0) & (ix < source_points)))
        and bool(np.all(np.abs(w.sum(axis=1) - 1) <= 1e-6))
    )
    try:
        lm = mf.read_landmark_map(path)
    except mf.FormatError as exc:
        assert not ok, exc
        assert exc.field.split("[")[0] in {"indices", "weights", "source_points", "sample_count"}, exc
    else:
        assert ok
        assert lm.k == k and lm.indices.dtype == np.int64
        mf.write_landmark_map(path, lm)
        assert mf.first_difference(mf.read_landmark_map(path), lm) is None


@FUZZ
@given(st.binary(max_size=500))
def test_decode_packet_random(data):
    try:
        mf.decode_packet(data)
    except mf.FormatError:
        pass


@FUZZ
@given(
    st.recursive(
        st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False) | st.text(max_size=5),
        lambda c: st.lists(c, max_size=4) | st.dictionaries(st.text(max_size=6), c, max_size=4),
        max_leaves=20,
    )
)
def test_json_readers_on_random_documents(doc):
    import json

    for kind, fmt in [
        ("scheme", "mimic.scheme"),
        ("points", "mimic.points"),
        ("samples", "mimic.samples"),
        ("character", "mimic.character"),
    ]:
        if isinstance(doc, dict):
            doc = {**doc, "format": fmt, "version": 1}
        _try("doc.json", kind, json.dumps(doc).encode())
    _try("doc.ljson", "ljson", json.dumps(doc).encode())
    # Kind inference looks at "format" whatever it holds.
    _try("doc.json", None, json.dumps({"format": doc, "version": 1}).encode())
    if isinstance(doc, dict):
        _try(
            "doc.json",
            "character",
            json.dumps(
                {
                    **doc,
                    "format": "mimic.character",
                    "version": 1,
                    "dims": 2,
                    "sketches": [{"slot": doc, "landmarks": []}],
                }
            ).encode(),
        )


def test_unknown_json_keys_are_ignored(tmp_path):
    import json

    doc = json.loads((VALID / "samples_paper38.json").read_text())
    doc["future_key"] = {"x": 1}
    doc["samples"][0]["also_new"] = [1, 2]
    f = tmp_path / "s.json"
    f.write_text(json.dumps(doc))
    s = mf.read_samples(f)
    mf.write_samples(f, s)
    assert "future_key" not in f.read_text() and "also_new" not in f.read_text()
