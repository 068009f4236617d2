"""The Examples sections of the public docstrings run and hold."""

import doctest
import importlib
import pkgutil

import mimic_formats
import pytest

MODULES = sorted(
    m.name for m in pkgutil.iter_modules(mimic_formats.__path__, "mimic_formats.") if m.name != "mimic_formats.__main__"
)


@pytest.mark.parametrize("name", ["mimic_formats"] + MODULES)
def test_docstring_examples(name):
    mod = importlib.import_module(name)
    result = doctest.testmod(mod, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0
