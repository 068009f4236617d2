"""Access to `mimic_formats`, the only way the modeler reads and writes files.

Names are looked up when first used, so the modeler imports (and its math is
usable) even where a reader is missing; a missing reader becomes a clear
`ModelerError` instead of an ImportError at start-up.
"""

import importlib

from .errors import ModelerError

# Where each name lives, in case the package's __init__ does not re-export it.
_SUBMODULES = ("scheme", "samples", "points", "track", "ref68", "expression_model", "character", "errors")


def get(name):
    """Return ``mimic_formats.<name>`` (searching its submodules too)."""
    try:
        top = importlib.import_module("mimic_formats")
    except ImportError as exc:  # pragma: no cover - broken install
        raise ModelerError(f"mimic_formats is not importable ({exc})") from None
    if hasattr(top, name):
        return getattr(top, name)
    for sub in _SUBMODULES:
        try:
            mod = importlib.import_module(f"mimic_formats.{sub}")
        except ImportError:
            continue
        if hasattr(mod, name):
            return getattr(mod, name)
    raise ModelerError(f"mimic_formats has no '{name}' (not written yet?)")


def format_error():
    """The `mimic_formats.FormatError` class (or a stand-in never raised)."""
    try:
        return get("FormatError")
    except ModelerError:
        return ModelerError
