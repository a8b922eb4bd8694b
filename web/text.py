"""Markdown helpers shared by the panels, the event log and the sessions."""

import re

_MARKDOWN_SPECIAL = re.compile(r"([\\`*_{}\[\]<>()#+!|~])")
_LINE_BREAKS = re.compile(r"\r\n|[\n\r\v\f\x1c-\x1e\x85\u2028\u2029]")
_CONTROL = re.compile(r"[\x00-\x08\x0e-\x1b\x1f\x7f-\x84\x86-\x9f]")
LINE_BREAK_SHOWN = " ⏎ "
"""What a line break inside one text shows as: a text is one line of the page."""


def markdown_escape(text: str) -> str:
    """``text`` with Markdown's special characters escaped, its line breaks shown
    as ``LINE_BREAK_SHOWN`` and other control characters dropped, for one line
    of a status or the event log (a text with a line break in it could otherwise
    forge a line of its own: an event that seems to come from elsewhere)."""
    one_line = _LINE_BREAKS.sub(LINE_BREAK_SHOWN, _CONTROL.sub("", text))
    return _MARKDOWN_SPECIAL.sub(r"\\\1", one_line)
