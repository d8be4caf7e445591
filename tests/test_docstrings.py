"""Every public function, class and method documents every parameter, and
what it returns.

As python-control's ``docstrings_test.py`` does: walk the public API (the
``__all__`` of the package, of each layer and of the user-facing modules),
read each signature with ``inspect`` and each docstring's numpydoc
``Parameters`` section with numpydoc's own parser, and fail naming what is
undocumented. Classes document their constructor's parameters in the class
docstring (a dataclass's fields as ``Attributes``); a parameter listed as
``q, v`` documents both; a method without a docstring of its own relies on
the one it overrides.
"""

from __future__ import annotations

import importlib
import inspect

import pytest
from numpydoc.docscrape import NumpyDocString

#: Parameters that never need a line: the instance, and catch-alls documented in prose.
IMPLICIT = {"self", "cls"}


#: The namespaces whose ``__all__`` is the public API.
PUBLIC = ("underact", "underact.model", "underact.model.models", "underact.control", "underact.control.references",
          "underact.planning", "underact.analysis", "underact.simulation", "underact.simulation.batch",
          "underact.studies", "underact.viz.plots", "underact.viz.zero_dynamics", "underact.viz.studies",
          "underact.viz.playback", "underact.apps.cli", "underact.apps.paper", "underact.apps.benchmark")


def public_objects():
    """(qualified name, object) of everything public, each once, where it is defined."""
    seen = set()
    for module_name in PUBLIC:
        module = importlib.import_module(module_name)
        for name in getattr(module, "__all__", ()):
            obj = getattr(module, name)
            if inspect.ismodule(obj) or id(obj) in seen or not (inspect.isclass(obj) or inspect.isfunction(obj)):
                continue
            if getattr(obj, "__module__", "").split(".")[0] != "underact":
                continue
            seen.add(id(obj))
            yield f"{obj.__module__}.{obj.__qualname__}", obj
            if inspect.isclass(obj):
                yield from _methods(obj)


def _methods(cls):
    for name, member in vars(cls).items():
        function = member.__func__ if isinstance(member, (staticmethod, classmethod)) else member
        if name.startswith("_") and name != "__call__" or not inspect.isfunction(function):
            continue
        yield f"{cls.__module__}.{cls.__qualname__}.{name}", function


def documented(doc: str | None, sections: tuple[str, ...] = ("Parameters",)) -> set[str]:
    names = set()
    parsed = NumpyDocString(inspect.cleandoc(doc or ""))
    for section in sections:
        for entry in parsed.get(section, []):
            names |= {name.strip().lstrip("*") for name in entry.name.split(",")}
    return names


def undocumented(obj) -> list[str]:
    target = obj.__init__ if inspect.isclass(obj) else obj
    if inspect.isclass(obj) and obj.__init__ is object.__init__:
        return []
    try:
        parameters = inspect.signature(target).parameters
    except (TypeError, ValueError):
        return []
    wanted = [name for name, p in parameters.items() if name not in IMPLICIT
              and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)]
    doc = obj.__doc__ if inspect.isclass(obj) else target.__doc__
    if not wanted:
        return []
    if not doc and not inspect.isclass(obj):
        return wanted
    if inspect.isclass(obj):
        have = documented(doc, ("Parameters", "Attributes")) | documented(target.__doc__)
    else:
        have = documented(doc)
    return [name for name in wanted if name not in have]


OBJECTS = list(public_objects())


@pytest.mark.parametrize("name, obj", OBJECTS, ids=[name for name, _ in OBJECTS])
def test_every_parameter_is_documented(name, obj):
    missing = undocumented(obj)
    if missing and inspect.isfunction(obj) and obj.__doc__ is None and "." in obj.__qualname__:
        # an override without a docstring of its own: the base class documents it
        owner = obj.__qualname__.rsplit(".", 1)[0]
        base_doc = _base_docstring(name, owner, obj.__name__)
        missing = [p for p in missing if p not in documented(base_doc)] if base_doc else missing
    assert not missing, f"{name} does not document {missing}"


def undocumented_return(obj) -> bool:
    """Whether a function with a docstring of its own and a return annotation
    other than None lacks a numpydoc ``Returns`` (or ``Yields``) section."""
    if inspect.isclass(obj) or not obj.__doc__:
        return False
    annotation = inspect.signature(obj).return_annotation
    if annotation in (inspect.Signature.empty, None, "None"):
        return False
    parsed = NumpyDocString(inspect.cleandoc(obj.__doc__))
    return not (parsed.get("Returns") or parsed.get("Yields"))


@pytest.mark.parametrize("name, obj", OBJECTS, ids=[name for name, _ in OBJECTS])
def test_every_returned_value_is_documented(name, obj):
    assert not undocumented_return(obj), f"{name} returns a value but has no Returns section"


def _base_docstring(qualified: str, owner: str, method: str) -> str | None:
    module = importlib.import_module(qualified.rsplit("." + owner, 1)[0])
    cls = getattr(module, owner.split(".")[0])
    for base in cls.__mro__[1:]:
        doc = getattr(getattr(base, method, None), "__doc__", None)
        if doc:
            return doc
    return None


def test_the_walk_finds_the_api_and_the_check_bites():
    names = {name for name, _ in OBJECTS}
    assert "underact.model.system.load" in names and "underact.control.collocated.CollocatedPFL" in names

    def half_documented(a, b):
        """Parameters
        ----------
        a
            Documented.
        """

    assert undocumented(half_documented) == ["b"]

    def unsaid() -> float:
        """A number."""

    assert undocumented_return(unsaid)
