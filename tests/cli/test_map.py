"""``fault-tolerance map``: JSON, output files, plots, HTML and bad input."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from fault_tolerance.errors import InputError
from fault_tolerance.mapping import map as ft_map
from fault_tolerance.mapping.output import read
from tests.helpers import DATA, ROOT

SMALL = ("--samples", "3000", "--chunk-size", "1024", "--voxel", "0.3")


def test_json_is_one_object_with_schema_and_levels(run_cli):
    code, out, err = run_cli("map", "table2-7r", *SMALL, "--failures", "2", "--json")
    assert code == 0, err
    d = json.loads(out)
    assert d["schema"] == "fault-tolerance/map/1" and d["version"]
    assert [lvl["f"] for lvl in d["failures"]] == [1, 2]
    lvl = d["failures"][0]
    res = ft_map("table2-7r", samples=3000, chunk_size=1024, voxel=0.3, max_failures=2)
    assert lvl["worst"] == res.levels[0].worst and lvl["bound"] == pytest.approx(7 ** -0.5)
    assert lvl["mean"] == res.levels[0].mean
    assert len(lvl["worst_joints"]) == 1 and lvl["worst_joints"][0] in d["joints"]
    assert sum(lvl["histogram"]) == 3000
    assert "centers" not in json.dumps(d) and d["workspace"]["cells"] == res.workspace.count.size
    assert d["workspace"]["fraction_best_at_threshold"] == pytest.approx(res.workspace_fraction)


@pytest.mark.parametrize("suffix", [".npz", ".parquet"])
def test_out_file_round_trip(run_cli, tmp_path, suffix):
    path = tmp_path / f"map{suffix}"
    code, out, err = run_cli("map", "table2-7r", *SMALL, "--out", str(path))
    assert code == 0, err
    cols, stats = read(path)
    res = ft_map("table2-7r", samples=3000, chunk_size=1024, voxel=0.3)
    np.testing.assert_array_equal(cols["count"], res.workspace.count)
    np.testing.assert_array_equal(cols["best_rho1"], res.workspace.best)
    np.testing.assert_array_equal(np.c_[cols["x"], cols["y"], cols["z"]], res.workspace.centers)
    assert stats["schema"] == "fault-tolerance/map/1" and stats["samples"] == 3000
    assert [p.name for p in tmp_path.iterdir()] == [path.name]  # no temporary left


@pytest.mark.slow
def test_planar_plot_and_html(run_cli, tmp_path):
    png, html = tmp_path / "m.png", tmp_path / "m.html"
    code, out, err = run_cli("map", str(DATA / "planar4r.csv"), "--task", "planar",
                             "--samples", "2000", "--voxel", "0.2", "--plot", str(png),
                             "--html", str(html))
    assert code == 0, err
    assert png.read_bytes()[:4] == b"\x89PNG"
    page = html.read_text()
    assert "<html" in page.lower() and "best rho_1" in page
    assert "planar4r" in out and "squares of 0.2 m" in out


@pytest.mark.parametrize("argv,message", [
    (("--samples", "0"), "--samples must be >= 1"),
    (("--voxel", "-1"), "--voxel must be a positive size"),
    (("--threshold", "1.5"), "--threshold must be in [0, 1]"),
    (("--workers", "2", "--scheduler", "tcp://127.0.0.1:8786"), "not allowed with"),
    (("--scheduler", "127.0.0.1"), "--scheduler must be an address like tcp://"),
    (("--out", "map.csv"), "must end with .parquet or .npz"),
])
def test_bad_input_is_one_error_line(run_cli, tmp_path, monkeypatch, argv, message):
    monkeypatch.chdir(tmp_path)
    code, out, err = run_cli("map", "table2-7r", *argv)
    assert code == 2 and out == ""
    assert err.startswith("error:") and message in err and err.count("\n") == 1
    assert list(tmp_path.iterdir()) == []


def test_constant_jacobian_source_is_refused(run_cli):
    code, out, err = run_cli("map", "table1-gsp7", "--samples", "10")
    assert code == 2 and "constant Jacobian" in err


def test_help_text_lists_examples(run_cli):
    code, text, _ = run_cli("map", "--help")
    assert code == 0
    assert "examples:" in text and "fault-tolerance map panda" in text
    assert "dask scheduler" in text and "--scheduler" in text


@pytest.mark.slow
@pytest.mark.xdist_group("dask")
def test_scheduler_option_gives_the_in_process_json(run_cli, dask_cluster):
    argv = ("map", "table2-7r", *SMALL, "--failures", "2", "--json")
    code, local, err = run_cli(*argv)
    assert code == 0, err
    code, remote, err = run_cli(*argv, "--scheduler", dask_cluster.scheduler_address)
    assert code == 0, err
    assert json.loads(remote) == json.loads(local)


# ------------------------------------------------------------------ messages speak flags
TINY = ("--samples", "600", "--chunk-size", "512", "--voxel", "0.3", "--no-progress")


def test_failures_above_n_names_the_flag(run_cli):
    code, out, err = run_cli("map", "table2-7r", *TINY, "--failures", "8")
    assert code == 2 and out == ""
    assert err.strip() == "error: --failures must be <= 7 (cannot fail 8 of 7 joints), got 8"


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


def test_help_examples_name_sources_that_exist(run_cli):
    # Before: 'map planar4r.csv --task planar' (help) and 'map tests/data/planar4r.csv'
    # (docs/map.md) named files a user does not have; the built-in is 'planar4r'.
    import re

    code, out, _ = run_cli("map", "--help")
    assert code == 0
    doc = (ROOT / "docs" / "map.md").read_text()
    for text in (out, doc):
        sources = re.findall(r"fault-tolerance map (\S+)", text)
        assert sources and "planar4r" in sources
        assert not [s for s in sources if s.endswith(".csv")], sources
    code, out, err = run_cli("map", "planar4r", "--task", "planar", "--voxel", "0.1",
                             "--samples", "1000", "--no-progress", "--json")
    assert code == 0, err
    assert json.loads(out)["task"] == "planar"


def test_the_help_example_keeps_its_line_continuation(run_cli):
    # the epilog's "\" + newline was a Python line continuation: help printed
    # "--failure-mode both       --failure-probability ..." on one line
    code, out, _ = run_cli("map", "--help")
    assert code == 0
    assert "--failure-mode both \\\n      --failure-probability 0.01," in out
    assert not [ln for ln in out.splitlines() if ln.startswith("  fault-tolerance ")
                and re.search(r"\S {3,}--", ln)]
