"""mimic modeler: expression models and characters from curated data.

The math (sections 3.1, 3.3 and the Appendix of Cao & Guo) lives in plain
functions on numpy arrays, by topic:

- `modeler.align`: similarity alignment (eq. 16-18)
- `modeler.procrustes`: generalised Procrustes analysis into the model frame
- `modeler.pca`: the expression model (PCA, eq. 7-8)
- `modeler.character`: the imitation model of a drawn character (eq. 9-12)
- `modeler.tps`: thin-plate splines (the warp of `modeler.prefill`)
- `modeler.prefill`: pre-filled sketches carried over from the face model
- `modeler.mesh3d`: 3D (mesh) characters: meshes, targets, pre-filling
- `modeler.render`: off-screen drawing of characters (sheets, track frames)
- `modeler.classify`: expression classes in expression space (section 5)

`modeler.cli` is the ``modeler`` command.
"""

from .align import Similarity, apply_similarity, compose_similarity, invert_similarity, similarity_align
from .character import Imitation, build_character, character_shape, mode_inconsistency
from .classify import *  # noqa: F403 (re-exported: classify.__all__)
from .classify import __all__ as _CLASSIFY_ALL
from .errors import ModelerError
from .mesh3d import decimate_mesh, find_targets, load_mesh, load_targets, mesh_view, prefill_mesh
from .pca import *  # noqa: F403 (re-exported: pca.__all__)
from .pca import __all__ as _PCA_ALL
from .prefill import Correspondence, prefill_sketches, read_correspondence, remove_pose, resolve_correspondence
from .procrustes import generalized_procrustes, to_model_frame
from .render import pose_transforms, render_shape, render_sheet, render_track, track_shapes
from .tps import ThinPlateSpline, tps_eval, tps_fit

__all__ = [
    "ModelerError",
    "Similarity",
    "similarity_align",
    "apply_similarity",
    "invert_similarity",
    "compose_similarity",
    "generalized_procrustes",
    "to_model_frame",
    *_PCA_ALL,
    "Imitation",
    "build_character",
    "character_shape",
    "mode_inconsistency",
    "ThinPlateSpline",
    "tps_fit",
    "tps_eval",
    "Correspondence",
    "read_correspondence",
    "resolve_correspondence",
    "remove_pose",
    "prefill_sketches",
    "load_mesh",
    "decimate_mesh",
    "find_targets",
    "load_targets",
    "mesh_view",
    "prefill_mesh",
    "track_shapes",
    "pose_transforms",
    "render_shape",
    "render_sheet",
    "render_track",
    *_CLASSIFY_ALL,
]
