"""QA pass: map's bad-input messages speak flags; counts parse as users write them."""

from __future__ import annotations

import json

import pytest

from fault_tolerance.errors import InputError
from fault_tolerance.mapping import map as ft_map
from tests.helpers import ROOT

SMALL = ("--samples", "600", "--chunk-size", "512", "--voxel", "0.3", "--no-progress")


def test_failures_above_n_names_the_flag(run_cli):
    code, out, err = run_cli("map", "table2-7r", *SMALL, "--failures", "8")
    assert code == 2 and out == ""
    assert err.strip() == "error: --failures must be <= n = 7, got 8"


def test_huge_chunk_size_is_refused_up_front(run_cli):
    # Before: one chunk of 10^8 configurations (Jacobians ~34 GB) was allocated at once.
    code, out, err = run_cli("map", "table2-7r", "--samples", "1000", "--chunk-size",
                             "100000000", "--no-progress")
    assert code == 2 and out == ""
    assert err.startswith("error: --chunk-size must be an integer in [1, 1048576]")
    with pytest.raises(InputError, match="chunk_size must be an integer in") as info:
        ft_map("table2-7r", samples=10, chunk_size=2**21)
    assert "--" not in str(info.value)


def test_samples_accepts_scientific_notation(run_cli):
    code, out, err = run_cli("map", "table2-7r", "--samples", "6e2", "--chunk-size", "512",
                             "--voxel", "0.3", "--no-progress", "--json")
    assert code == 0, err
    assert json.loads(out)["samples"] == 600
    code, out, err = run_cli("map", "table2-7r", "--samples", "1.5", "--no-progress")
    assert code == 2 and "expected a whole number" in err


def test_help_examples_name_sources_that_exist(run_cli, capsys):
    # Before: 'map planar4r.csv --task planar' (help) and 'map tests/data/planar4r.csv'
    # (docs/map.md) named files a user does not have; the built-in is 'planar4r'.
    import re

    from fault_tolerance.cli import main

    with pytest.raises(SystemExit):
        main(["map", "--help"])
    out = capsys.readouterr().out
    doc = (ROOT / "docs" / "map.md").read_text()
    for text in (out, doc):
        sources = re.findall(r"fault-tolerance map (\S+)", text)
        assert sources and "planar4r" in sources
        assert not [s for s in sources if s.endswith(".csv")], sources
    code, out, err = run_cli("map", "planar4r", "--task", "planar", "--voxel", "0.1",
                             "--samples", "1000", "--no-progress", "--json")
    assert code == 0, err
    assert json.loads(out)["task"] == "planar"
