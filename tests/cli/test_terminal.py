"""On a stream that cannot encode Unicode (LANG=C), tables keep their columns aligned."""

from __future__ import annotations

import io
import sys

import pytest


def run_ascii(monkeypatch, *argv: str) -> str:
    """Run the CLI in-process with stdout an ASCII text stream; returns what it wrote."""
    from fault_tolerance.cli import main

    raw = io.BytesIO()
    out = io.TextIOWrapper(raw, encoding="ascii", write_through=True)
    monkeypatch.setattr(sys, "stdout", out)
    assert main(list(argv)) == 0
    out.flush()
    return raw.getvalue().decode("ascii")


def table_blocks(text: str) -> list[list[str]]:
    """Runs of consecutive lines that contain a column separator."""
    blocks, cur = [], []
    for line in text.splitlines():
        if "|" in line:
            cur.append(line.rstrip())
        elif cur:
            blocks.append(cur)
            cur = []
    return blocks + ([cur] if cur else [])


@pytest.mark.parametrize("argv", [
    ("map", "table2-7r", "--samples", "64"),
    ("analyze", "table2-7r", "--failures", "2"),
    ("rank", "table2-7r", "--orders", "12", "--samples", "16", "--top", "3"),
])
def test_ascii_tables_are_aligned_and_spelled_out(monkeypatch, capsys, argv):
    text = run_ascii(monkeypatch, *argv)
    assert "?" not in text  # every character the output uses has an ASCII spelling
    blocks = table_blocks(text)
    assert blocks
    for block in blocks:
        bars = {tuple(i for i, c in enumerate(line) if c in "|+") for line in block}
        assert len(bars) == 1, block  # every row puts its separators in the same columns
