"""Griffe extension for the API pages: Sphinx roles in docstrings (``:class:`StepOutput```) as code.

The package's docstrings cross-reference with reStructuredText roles; the Markdown renderer of
the API pages would show the role's name. This turns ``:role:`target``` into ```target``` (the
part after the last dot for ``~``-prefixed targets), nothing else.
"""

from __future__ import annotations

import re

import griffe

ROLE = re.compile(r":(?:py:)?(?:class|func|meth|mod|data|attr|obj|exc|const):`~?([^`]+)`")


class SphinxRoles(griffe.Extension):
    def on_instance(self, *, obj, **kwargs) -> None:
        if obj.docstring is not None:
            obj.docstring.value = ROLE.sub(lambda m: f"`{m[1].rsplit('.', 1)[-1]}`" if m[0].count("~")
                                           else f"`{m[1]}`", obj.docstring.value)
