"""The real dlib reference tracks under ../shared/data (skipped where absent)."""

import mimic_formats as mf
import numpy as np
import pytest
from mf_testpaths import SHARED_DATA

FRANCK = SHARED_DATA / "video" / "franck.ref68.csv"


@pytest.mark.skipif(not FRANCK.exists(), reason=f"{FRANCK} is absent (shared data not laid out here)")
def test_franck_reference_track():
    r = mf.read_ref68(FRANCK)
    assert len(r) == 4998
    assert r.found.all()
    assert r.frame.tolist() == list(range(4998))
    assert np.isfinite(r.points).all()
    # A face in a 360 x 288 video, as the paper's.
    assert 0 <= r.points[..., 0].min() and r.points[..., 0].max() < 360
    assert r.to_scheme("paper38")[:5].shape == (5, 38, 2)
