"""Every public function and class documents every parameter of its signature.

In the style of python-control's ``control/tests/docstrings_test.py``: the
numpydoc ``Parameters`` section of each public callable (the names in the
``__all__`` of the public modules, and the public methods of the public
classes) is parsed, and a signature parameter it does not name fails the
test.  Names may be grouped (``start, end : str``); ``*args``/``**kwargs``
are named with their stars or without.  A deprecated alias (a keyword
accepted through :func:`pipefsi._deprecation.renamed`) is not in the
signature and needs no entry.

A class may document its constructor's parameters under ``Attributes``
(the fields of a dataclass).  The parser is the few lines below rather than numpydoc's (which would bring
Sphinx into the test dependencies for one section header).
"""

from __future__ import annotations

import importlib
import inspect
import re

import pytest

MODULES = [
    "pipefsi", "pipefsi.analysis", "pipefsi.materials", "pipefsi.model", "pipefsi.schema",
    "pipefsi.units", "pipefsi.variants", "pipefsi.results", "pipefsi.quantities",
    "pipefsi.modal", "pipefsi.state", "pipefsi.errors", "pipefsi.elements.point",
    "pipefsi.io", "pipefsi.io.modelfile", "pipefsi.io.results", "pipefsi.plot",
    "pipefsi.studies", "pipefsi.studies.params", "pipefsi.studies.runner",
    "pipefsi.studies.sensitivity", "pipefsi.studies.calibration", "pipefsi.studies.tracking",
    "pipefsi.timedomain",
]

_HEADER = re.compile(r"^\s*(Parameters|Attributes)\s*\n\s*-{3,}\s*$", re.M)
_NEXT = re.compile(r"^\s*(Parameters|Returns|Yields|Raises|Warns|See Also|Notes|References|"
                   r"Examples|Attributes|Methods|Other Parameters)\s*\n\s*-{3,}\s*$", re.M)


def documented_parameters(doc: str | None, sections=("Parameters",)) -> set[str]:
    """Names in the numpydoc ``Parameters`` section of ``doc`` (or other ``sections``)."""
    if not doc:
        return set()
    doc = inspect.cleandoc(doc)
    names: set[str] = set()
    for m in _HEADER.finditer(doc):
        if m.group(1) not in sections:
            continue
        body = doc[m.end():]
        n = _NEXT.search(body)
        body = body[:n.start()] if n else body
        for line in body.splitlines():
            if not line or line[0].isspace():     # descriptions are indented
                continue
            head = line.split(" : ")[0].rstrip(":").strip()
            for name in head.split(","):
                names.add(name.strip().lstrip("*"))
    return names


def _callables():
    seen = set()
    for modname in MODULES:
        mod = importlib.import_module(modname)
        for name in getattr(mod, "__all__", ()):
            obj = getattr(mod, name, None)
            if obj is None or inspect.ismodule(obj) or id(obj) in seen:
                continue
            if not (inspect.isfunction(obj) or inspect.isclass(obj)):
                continue
            if not getattr(obj, "__module__", "").startswith("pipefsi"):
                continue
            seen.add(id(obj))
            yield f"{obj.__module__}.{obj.__qualname__}", obj
            if inspect.isclass(obj):
                for mname, meth in vars(obj).items():
                    if mname.startswith("_") or not inspect.isfunction(meth):
                        continue
                    yield f"{obj.__module__}.{obj.__qualname__}.{mname}", meth


CALLABLES = dict(_callables())


def _signature_parameters(obj) -> list[str]:
    if inspect.isclass(obj):
        if issubclass(obj, BaseException):
            return []
        try:
            sig = inspect.signature(obj)
        except (TypeError, ValueError):
            return []
    else:
        sig = inspect.signature(obj)
    return [p.name for p in sig.parameters.values() if p.name not in ("self", "cls")]


@pytest.mark.parametrize("name", sorted(CALLABLES))
def test_every_signature_parameter_is_documented(name):
    obj = CALLABLES[name]
    params = _signature_parameters(obj)
    if not params:
        return
    # a class (a dataclass) may document its fields as Attributes
    sections = ("Parameters", "Attributes") if inspect.isclass(obj) else ("Parameters",)
    documented = documented_parameters(obj.__doc__, sections)
    missing = [p for p in params if p not in documented]
    assert not missing, f"{name}: parameters not in the docstring's Parameters section: {missing}"


def test_the_parser_reads_grouped_names_and_stops_at_the_next_section():
    doc = """Summary.

    Parameters
    ----------
    a, b : float
        Two.
    *args : tuple
    c : int, optional
        Text ``x : y`` in a description is not a name.

    Returns
    -------
    d : float
    """
    assert documented_parameters(doc) == {"a", "b", "args", "c"}
    assert documented_parameters("No sections.") == set()


def test_the_test_sees_the_public_api():
    """Guard against an empty parametrisation (a test that cannot fail)."""
    for name in ("pipefsi.analysis.natural_frequencies", "pipefsi.analysis.frequency_response",
                 "pipefsi.studies.runner.sweep", "pipefsi.model.Model.replace"):
        assert name in CALLABLES
    assert len(CALLABLES) > 60
