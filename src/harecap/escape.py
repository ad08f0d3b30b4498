"""Text from runs, trajectories and servers, made safe for the formats harecap writes.

Labels, task ids, model names and everything a model wrote are data nobody here controls. Each
output format has one function here that every writer of that format calls on such text:

- :func:`markdown_text` for a Markdown table cell, title or note (no HTML, no links, no table
  breaks);
- :func:`csv_cell` for a CSV cell that a spreadsheet would otherwise evaluate as a formula;
- :func:`terminal_text` for a line printed to a terminal (no control sequences), and
  :func:`terminal_line` for a text the terminal viewer prints within one line.
"""

from __future__ import annotations

import re

_MARKDOWN_SPECIAL = {
    "&": "&amp;",
    "<": "&lt;",
    ">": "&gt;",
    "\\": "\\\\",
    "|": "\\|",
    "`": "\\`",
    "\n": " ",
    "\r": " ",
}


def markdown_text(text: str) -> str:
    r"""Text shown literally in Markdown: no HTML tag, entity, link, code span or cell break.

    ``<``, ``>`` and ``&`` become HTML entities (a renderer that allows raw HTML shows them as
    characters); ``|``, backticks, backslashes and the ``](`` that would open a link target
    are backslash-escaped; line breaks become spaces (a table row is one line). Brackets
    alone stay as they are (``qwen [SIMULATED]``): without ``](`` they make no link in a
    table cell or note.

    >>> print(markdown_text('<img src=x onerror="alert(1)"> [a](javascript:x) | b'))
    &lt;img src=x onerror="alert(1)"&gt; [a\](javascript:x) \| b
    >>> markdown_text("sim:default [SIMULATED]")
    'sim:default [SIMULATED]'
    """
    return "".join(_MARKDOWN_SPECIAL.get(ch, ch) for ch in text).replace("](", "\\](")


_FORMULA_START = ("=", "+", "-", "@", "\t", "\r", "\n")
_NUMBER = re.compile(r"[+-]?(\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?")


def csv_cell(text: str) -> str:
    """A CSV text cell that no spreadsheet evaluates: a leading ``'`` before a formula start.

    A cell starting with ``=``, ``+``, ``-``, ``@``, a tab or a line break is what spreadsheets
    treat as a formula; it gets a leading apostrophe (shown by none of them, and dropped by
    none of harecap's readers, which read numbers from their own columns). A plain number such
    as ``-0.5`` is left alone.

    >>> print(csv_cell("=1+2"), csv_cell("-0.5"), csv_cell("@SUM(A1)"), csv_cell("recap"))
    '=1+2 -0.5 '@SUM(A1) recap
    """
    if text.startswith(_FORMULA_START) and not _NUMBER.fullmatch(text):
        return "'" + text
    return text


_CONTROLS = "\x00-\x1f\x7f-\x9f"
"""C0 and C1 control characters (ESC, CSI, BEL, backspace, line breaks, ...), as a regex range."""
_CONTROL = re.compile(f"[{_CONTROLS}]")
_CONTROL_OR_BIDI = re.compile(f"[{_CONTROLS}\u200e\u200f\u202a-\u202e\u2066-\u2069]")
"""The control characters and the bidirectional marks and overrides."""


def terminal_text(text: str) -> str:
    r"""Text with every control character but newline and tab replaced by ``?``.

    ESC (and so every ANSI or OSC sequence), BEL, backspace, carriage return and the C1 controls
    cannot move the cursor, recolour the terminal or rewrite its title.

    >>> terminal_text("cut \x1b[31monion1\x1b[0m\rX\tY")
    'cut ?[31monion1?[0m?X\tY'
    """
    return _CONTROL.sub(lambda m: m[0] if m[0] in "\n\t" else "?", text)


def terminal_line(text: object) -> str:
    r"""``text`` within a line of a terminal: no control character, no bidirectional override.

    Line breaks and tabs become spaces; the other control characters are removed.

    >>> terminal_line("put\x1b[2J bread\non table\x07\u202e")
    'put[2J bread on table'
    """
    return _CONTROL_OR_BIDI.sub(lambda m: " " if m[0] in "\n\r\t" else "", str(text))
