"""What the ``modeler`` commands share about the files they read and write:
reading a model, refusing an output path before any work is done, the
references a written file keeps to the files it came from, and the backup an
in-place run keeps. Files themselves are written by `mimic_formats`, which
checks what it writes and writes atomically (a temporary file beside the
target, then a rename).
"""

import os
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


def _same_file(a, b):
    """Whether writing `b` would overwrite the file `a` (an in-place run)."""
    try:
        return os.path.samefile(a, b)
    except OSError:
        return Path(a).resolve() == Path(b).resolve()


def _keep_backup(path):
    """Copy `path` to ``<path>.bak`` (or ``.bak.2``, ``.bak.3``, … when taken)
    before it is overwritten; return the backup's path.

    An earlier backup is never replaced: it may hold the only copy of work
    that a later run would otherwise lose.
    """
    path = Path(path)
    backup = path.with_name(path.name + ".bak")
    n = 2
    while backup.exists():
        backup = path.with_name(f"{path.name}.bak.{n}")
        n += 1
    _formats.get("atomic_write_bytes")(backup, path.read_bytes())
    return backup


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
