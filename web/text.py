"""Markdown helpers shared by the panels, the event log and the sessions."""

import re

_MARKDOWN_SPECIAL = re.compile(r"([\\`*_{}\[\]<>()#+!|~])")


def markdown_escape(text: str) -> str:
    """``text`` with Markdown's special characters escaped, for status lines."""
    return _MARKDOWN_SPECIAL.sub(r"\\\1", text)
