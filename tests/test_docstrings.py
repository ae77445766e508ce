"""Every public name of ``resetband.__all__`` has a numpydoc docstring (the API reference is built from them).

Walks ``__all__`` (and the ``__all__`` of the public modules it lists, ``examples`` and ``plotting``): every
public class and function has a docstring of its own, every public method and property of a public class too, and
every function or method that takes parameters has a ``Parameters`` section naming each of them.
"""

from __future__ import annotations

import doctest
import importlib
import inspect
import pkgutil
import re
import types
from collections.abc import Callable, Iterator
from typing import Any

import pytest

import resetband

_SECTION = re.compile(r"^(\w[\w ]*)\n-{3,}\n", re.M)


def _public_objects() -> Iterator[tuple[str, Any]]:
    """``(qualified name, object)`` of every public function and class, ``resetband.X`` or ``resetband.mod.X``."""
    for name in resetband.__all__:
        obj = getattr(resetband, name)
        if isinstance(obj, types.ModuleType):
            for sub in obj.__all__:
                member = getattr(obj, sub)
                if inspect.isclass(member) or inspect.isfunction(member):  # not constants such as MAX_LEGEND
                    yield f"{name}.{sub}", member
        elif inspect.isclass(obj) or inspect.isfunction(obj):
            yield name, obj


def _members(cls: type) -> Iterator[tuple[str, Any]]:
    """Public methods and properties of ``cls``, including those it inherits from resetband's own classes."""
    seen: set[str] = set()
    for klass in cls.__mro__:
        if not klass.__module__.startswith("resetband"):
            continue
        for name, attr in vars(klass).items():
            if name.startswith("_") or name in seen:
                continue
            seen.add(name)
            if isinstance(attr, property | staticmethod | classmethod) or inspect.isfunction(attr):
                yield name, attr


def _function(attr: Any) -> Callable[..., Any] | None:
    if isinstance(attr, staticmethod | classmethod):
        return attr.__func__
    return attr if inspect.isfunction(attr) else None


def _own_doc(obj: Any) -> str:
    if inspect.isclass(obj):
        doc = obj.__dict__.get("__doc__") or ""
        # a dataclass without a docstring gets its signature as __doc__
        return "" if doc.startswith(f"{obj.__name__}(") else inspect.cleandoc(doc)
    return inspect.getdoc(obj) or ""


def _parameters(fn: Callable[..., Any]) -> list[str]:
    params = list(inspect.signature(fn).parameters.values())
    if params and params[0].name in ("self", "cls"):
        params = params[1:]
    return [("**" if p.kind is p.VAR_KEYWORD else "*" if p.kind is p.VAR_POSITIONAL else "") + p.name for p in params]


def _documented_parameters(doc: str) -> set[str] | None:
    """The names listed in the ``Parameters`` section (``a, b`` lines name two), or None without one."""
    sections = list(_SECTION.finditer(doc))
    for i, m in enumerate(sections):
        if m.group(1) == "Parameters":
            end = sections[i + 1].start() if i + 1 < len(sections) else len(doc)
            body = doc[m.end() : end]
            names: set[str] = set()
            for line in body.splitlines():
                if line and not line[0].isspace():
                    names |= {n.strip().split(" : ")[0].strip() for n in line.split(",")}
            return names
    return None


def _problems() -> list[str]:
    problems: list[str] = []

    def check_function(name: str, fn: Callable[..., Any]) -> None:
        doc = _own_doc(fn)
        if not doc:
            problems.append(f"{name}: no docstring")
            return
        params = _parameters(fn)
        if not params:
            return
        listed = _documented_parameters(doc)
        if listed is None:
            problems.append(f"{name}: no Parameters section for {', '.join(params)}")
            return
        missing = [p for p in params if p not in listed and p.lstrip("*") not in listed]
        if missing:
            problems.append(f"{name}: Parameters section does not list {', '.join(missing)}")

    for name, obj in _public_objects():
        if inspect.isfunction(obj):
            check_function(name, obj)
            continue
        if not _own_doc(obj):
            problems.append(f"{name}: no class docstring")
        if issubclass(obj, BaseException):
            continue
        for member, attr in _members(obj):
            if isinstance(attr, property):
                if not (attr.__doc__ or "").strip():
                    problems.append(f"{name}.{member}: property without a docstring")
                continue
            fn = _function(attr)
            if fn is not None:
                check_function(f"{name}.{member}", fn)
    return problems


def test_the_walk_covers_the_public_api() -> None:
    names = {name for name, _ in _public_objects()}
    assert {"Loop", "sidf", "tune_delta", "examples.mass", "plotting.bode_plot"} <= names
    members = dict(_members(resetband.SSigmaResult))
    assert {"plot", "s_db", "s_q_db"} <= set(members)  # inherited from the SSigmaDecibels mixin


def test_parameters_section_parser_reads_grouped_names() -> None:
    doc = "Summary.\n\nParameters\n----------\nplant, controller\n    The loop.\nx : float\n    A value.\n\n" \
          "Returns\n-------\nfloat\n    Not a parameter.\n"  # fmt: skip
    assert _documented_parameters(doc) == {"plant", "controller", "x"}
    assert _documented_parameters("Summary only.") is None


def test_every_public_name_has_a_numpydoc_docstring() -> None:
    problems = _problems()
    if problems:
        pytest.fail(f"{len(problems)} docstring problems:\n" + "\n".join(problems))


def test_docstring_examples_run() -> None:
    finder, runner = doctest.DocTestFinder(), doctest.DocTestRunner(optionflags=doctest.ELLIPSIS)
    examples = 0
    for info in pkgutil.iter_modules(resetband.__path__):
        if info.name.startswith("_"):
            continue
        module = importlib.import_module(f"resetband.{info.name}")
        for test in finder.find(module, module.__name__):
            if test.examples and test.name.startswith(module.__name__):
                examples += len(test.examples)
                runner.run(test)
    assert examples >= 10
    assert runner.failures == 0, f"{runner.failures} docstring examples failed (output above)"
