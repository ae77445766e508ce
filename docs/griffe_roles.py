"""A griffe extension for the API reference: the docstrings are numpydoc written for reading as plain text, with
Sphinx roles (``:func:`~resetband.sidf```) and reST literal-block markers (``::``). MkDocs renders Markdown, so
a role becomes inline code of its target (the last component with ``~``) and a paragraph ending in ``::`` ends in
``:`` (its indented block stays a code block)."""

from __future__ import annotations

import re
from typing import Any

import griffe

_ROLE = re.compile(r":(?:func|meth|class|data|attr|mod|exc|obj):`(~?)([^`]+)`")
_LITERAL = re.compile(r"(\S)::$", re.M)


def _role(match: re.Match[str]) -> str:
    tilde, target = match.groups()
    return f"`{target.rsplit('.', 1)[-1] if tilde else target}`"


def markdown(text: str) -> str:
    """``text`` with Sphinx roles as inline code and reST ``::`` paragraph ends as ``:``."""
    return _LITERAL.sub(r"\1:", _ROLE.sub(_role, text))


class SphinxRolesToMarkdown(griffe.Extension):
    """Rewrites each docstring with :func:`markdown` as griffe loads it."""

    def on_instance(self, *, obj: griffe.Object, **kwargs: Any) -> None:
        if obj.docstring is not None:
            obj.docstring.value = markdown(obj.docstring.value)
