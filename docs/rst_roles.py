"""A griffe extension for the API reference: the docstrings' reST roles as Markdown code.

equipoise's docstrings write ``:class:`~equipoise.x.Name``` and ````code````
(reST, readable in ``help()``); the site renders Markdown, where the role's
prefix would show literally.  This keeps the name (the last dotted part when
it starts with ``~``) as inline code.
"""

from __future__ import annotations

import re

from griffe import Extension, Object

_ROLE = re.compile(r":(?:class|func|meth|mod|attr|exc|data|obj):`(~?)([^`]+)`")


def _plain(match: re.Match) -> str:
    tilde, target = match.groups()
    return f"`{target.rsplit('.', 1)[-1] if tilde else target.lstrip('.')}`"


class RstRoles(Extension):
    def on_object(self, *, obj: Object, **kwargs) -> None:
        if obj.docstring is not None:
            obj.docstring.value = _ROLE.sub(_plain, obj.docstring.value)
