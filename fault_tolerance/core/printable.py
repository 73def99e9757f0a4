r"""Names from files shown as written: control characters replaced by visible escapes.

A DH table, a URDF or a CSV may name a robot or a joint with terminal escape sequences
(``ESC[31m``), carriage returns or bidirectional overrides. Printed raw they would act on
the terminal; :func:`visible` turns each into its Python escape (``\x1b``). Written into a
file's comment header, a newline in a name would start a line of its own (a forged
``# convention:`` or a data row): :func:`comment_lines` writes every header line visible.
"""

from __future__ import annotations

import re
from typing import Any

#: Characters that would act on the terminal instead of being shown: C0/C1 controls, DEL,
#: and the bidirectional overrides that reorder what the user sees.
CONTROL = re.compile("[\x00-\x1f\x7f-\x9f\u202a-\u202e\u2066-\u2069]")


def visible(text: Any) -> str:
    r"""``text`` with every control character replaced by its escape (ESC -> ``\x1b``)."""
    return CONTROL.sub(lambda m: m.group(0).encode("unicode_escape").decode("ascii"), str(text))


def visible_lines(text: Any) -> str:
    """:func:`visible` applied to each line of a multi-line text (the newlines kept)."""
    return "\n".join(visible(line) for line in str(text).split("\n"))


def comment_lines(comments: Any = (), **fields: Any) -> list[str]:
    """``# comment`` lines, then ``# key: value`` for each field that is not None.

    Every comment and value is :func:`visible`: one header line each, whatever it holds.
    """
    lines = [f"# {visible(c)}" for c in comments]
    lines += [f"# {key}: {visible(value)}" for key, value in fields.items() if value]
    return lines


__all__ = ["CONTROL", "comment_lines", "visible", "visible_lines"]
