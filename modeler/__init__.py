"""mimic modeler: expression models and characters from curated data.

The math (sections 3.1, 3.3 and the Appendix of Cao & Guo) lives in plain
functions on numpy arrays, by topic:

- `modeler.align`: similarity alignment (eq. 16-18)
- `modeler.procrustes`: generalised Procrustes analysis into the model frame
- `modeler.pca`: the expression model (PCA, eq. 7-8)
- `modeler.character`: the imitation model of a drawn character (eq. 9-12)

`modeler.cli` is the ``modeler`` command.
"""

from .align import (Similarity, apply_similarity, compose_similarity,
                    invert_similarity, similarity_align)
from .character import (Imitation, build_character, character_shape,
                        mode_inconsistency)
from .errors import ModelerError
from .pca import (ExpressionModel, align_to_model, build_model, choose_modes,
                  clamp, fit, mahalanobis, pca, project, reconstruct,
                  reconstruction_error)
from .procrustes import generalized_procrustes, to_model_frame

__all__ = [
    "ModelerError", "Similarity", "similarity_align", "apply_similarity",
    "invert_similarity", "compose_similarity", "generalized_procrustes",
    "to_model_frame", "ExpressionModel", "pca", "choose_modes", "project",
    "clamp", "reconstruct", "mahalanobis", "reconstruction_error",
    "build_model", "align_to_model", "fit", "Imitation", "build_character",
    "character_shape", "mode_inconsistency",
]
