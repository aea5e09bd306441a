"""The Examples sections of hhc's docstrings run as doctests.

Every module of the installed ``hhc`` package is searched (the package the tests import, so
CI checks what ``pip install`` gave); each docstring with examples is one test, and it fails
on the first example whose output differs (ELLIPSIS and NORMALIZE_WHITESPACE allowed).
Every public entry point at the top level (``hhc.__all__``) must have such an example.
"""

from __future__ import annotations

import doctest
import importlib
import inspect
import io
import pkgutil

import pytest

import hhc

FLAGS = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE


def _modules() -> list[str]:
    return ["hhc"] + sorted(m.name for m in pkgutil.walk_packages(hhc.__path__, "hhc."))


def _doctests() -> list[doctest.DocTest]:
    finder = doctest.DocTestFinder(exclude_empty=True)
    found: dict[str, doctest.DocTest] = {}
    for name in _modules():
        if name.endswith("__main__"):
            continue  # running it would run the command line
        for test in finder.find(importlib.import_module(name), name):
            if test.examples and test.name.startswith(name):  # defined here, not imported
                found.setdefault(test.name, test)
    return [found[k] for k in sorted(found)]


DOCTESTS = _doctests()


@pytest.mark.parametrize("test", DOCTESTS, ids=[t.name for t in DOCTESTS])
def test_docstring_examples(test, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # an example that writes files writes them here
    out = io.StringIO()
    runner = doctest.DocTestRunner(optionflags=FLAGS)
    runner.run(test, out=out.write, clear_globs=True)
    assert runner.failures == 0, out.getvalue()


def _public() -> list[tuple[str, object]]:
    """The functions and classes ``import hhc`` exports."""
    names = [n for n in getattr(hhc, "__all__", []) if not n.startswith("_")]
    objs = [(n, getattr(hhc, n)) for n in names]
    return [(n, o) for n, o in objs if inspect.isfunction(o) or inspect.isclass(o)]


PUBLIC = _public()


@pytest.mark.parametrize(
    "name, obj",
    PUBLIC or [pytest.param("", None, marks=pytest.mark.skip(reason="hhc exports none yet"))],
    ids=[n for n, _ in PUBLIC] or None,
)
def test_public_entry_points_have_a_doctest_example(name, obj):
    doc = inspect.getdoc(obj) or ""
    assert "Examples\n--------" in doc, f"hhc.{name}: no numpydoc Examples section"
    qualname = f"{obj.__module__}.{obj.__qualname__}"
    assert any(t.name == qualname for t in DOCTESTS), f"hhc.{name}: no example collected"
