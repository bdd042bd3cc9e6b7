"""MkDocs hook: the docstrings' Sphinx cross-reference roles shown as plain code.

The numpydoc docstrings of ``src/uavtrack`` write references as ``:class:`Name```, ``:meth:`name```
and so on (read by Python's ``help`` and IDEs as they are); mkdocstrings renders the backquoted
part as code and keeps the role's name as text before it. This hook drops that name, so the API
pages show ``Name`` alone, and a ``~`` prefix (the Sphinx short form) shows the last component.
"""

from __future__ import annotations

import re
from typing import Any

_ROLE = re.compile(r":(?:py:)?(?:class|meth|func|mod|attr|data|exc|obj|const|ref):(<code>)~?(?:[\w.]*\.)?")


def on_page_content(html: str, **kwargs: Any) -> str:
    """Strip the role names (``:meth:`` before ``<code>``) from a page's HTML."""
    return _ROLE.sub(r"\1", html)
