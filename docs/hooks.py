"""mkdocs hooks: the docstrings' reST roles (``:func:`x```) shown as plain code in the API pages.

The code's docstrings are Google style with reST inline roles, which Sphinx would link;
mkdocstrings renders them as Markdown, where a role is left as text before its code span.
"""

from __future__ import annotations

import re

ROLE = re.compile(r":(?:func|class|meth|mod|data|attr|exc|obj|math):(<code>)")


def on_page_content(html: str, **_: object) -> str:
    """Drop the role before each code span (``:func:<code>x</code>`` -> ``<code>x</code>``)."""
    return ROLE.sub(r"\1", html)
