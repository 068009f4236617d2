"""What the ``modeler`` commands share about the files they read and write:
reading a model, refusing an output path before any work is done, and the
references a written file keeps to the files it came from.
"""

from pathlib import Path

import numpy as np

from . import _formats
from .errors import ModelerError


def _check_output(path):
    """Refuse an output whose folder is missing before any work is done."""
    parent = Path(path).resolve().parent
    if not parent.is_dir():
        raise ModelerError(f"{path}: folder {parent} does not exist")
    if Path(path).is_dir():
        raise ModelerError(f"{path}: is a folder, expected a file name")


def _rel_path(target, output):
    """`target` relative to `output`'s folder when below it, else absolute."""
    out_dir = Path(output).resolve().parent
    path = Path(target).resolve()
    try:
        return str(path.relative_to(out_dir))
    except ValueError:
        return str(path)


def _model_ref(model, model_path, output):
    """Point a character at the model it pairs with: readers check the
    eigenvalues, and the imitation divides by their square roots."""
    ModelRef = _formats.get("ModelRef")
    return ModelRef(
        path=_rel_path(model_path, output),
        m=model.m,
        scheme=model.scheme.name,
        eigenvalues=np.asarray(model.eigenvalues),
    )


def _mf_imitation(im):
    MfImitation = _formats.get("Imitation")
    return MfImitation(
        mean=im.mean, modes=im.modes, sigma=im.sigma, modes_negative=im.modes_negative, sigma_negative=im.sigma_negative
    )


def _read_model(path):
    return _formats.get("read_expression_model")(path)
