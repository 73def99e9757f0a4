"""io/tables.py: Parquet, CSV and NPZ round trips, the CSV layout, and the optional pyarrow
checked before any work (the library and the map and rank commands)."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from fault_tolerance.io.files import OutputError
from fault_tolerance.io.tables import (
    PARQUET_EXTRA,
    check_table_output,
    read_table,
    table_format,
    write_table,
)

COLUMNS = {
    "rank": np.array([1, 2, 3]),
    "order": ["1,2,3", "-2,1,3", "3,2,1"],
    "pareto": np.array([True, False, True]),
    "rho": np.array([0.1, 1 / 3, np.nan]),
    "tiny": [5e-324, -0.0, 1e300],
}
META = {"schema": "fault-tolerance/rank/1", "source": "a; b: c", "seed": "7"}


@pytest.fixture
def no_pyarrow(monkeypatch):
    """``import pyarrow.parquet`` raises ImportError, as without the parquet extra."""
    monkeypatch.setitem(sys.modules, "pyarrow", None)
    monkeypatch.setitem(sys.modules, "pyarrow.parquet", None)


def _same(cols, expected):
    assert list(cols) == list(expected)
    for name, want in expected.items():
        got, want = np.asarray(cols[name]), np.asarray(want)
        assert got.dtype.kind == want.dtype.kind, name
        if want.dtype.kind == "f":
            np.testing.assert_array_equal(got, want)  # NaN equal to NaN, bit for bit otherwise
            assert np.array_equal(np.signbit(got), np.signbit(want)), name
        else:
            assert got.tolist() == want.tolist(), name


@pytest.mark.parametrize("suffix", [".csv", ".npz", ".parquet"])
def test_round_trip_keeps_values_types_and_metadata(tmp_path, suffix):
    if suffix == ".parquet":
        pytest.importorskip("pyarrow.parquet")
    path = tmp_path / f"t{suffix}"
    assert write_table(path, COLUMNS, META) == path
    cols, meta = read_table(path)
    _same(cols, COLUMNS)
    assert meta == META
    assert [p.name for p in tmp_path.iterdir()] == [path.name]  # no temporary file left


def test_csv_layout_is_a_comment_a_header_and_repr_floats(tmp_path):
    path = tmp_path / "t.csv"
    write_table(path, {"a": [1, 2], "x": np.array([0.1, 2 / 3]), "ok": [True, False]},
                {"schema": "s/1", "seed": "0"})
    assert path.read_text(encoding="utf-8").splitlines() == [
        "# schema: s/1; seed: 0", "a,x,ok", "1,0.1,True", f"2,{2 / 3!r},False"]


def test_empty_table_and_no_metadata(tmp_path):
    path = tmp_path / "e.npz"
    write_table(path, {"a": np.zeros(0)})
    cols, meta = read_table(path)
    assert meta == {} and cols["a"].shape == (0,)
    write_table(tmp_path / "e.csv", {"a": [], "b": []})
    assert (tmp_path / "e.csv").read_text() == "a,b\n"


def test_format_comes_from_the_suffix_and_bad_tables_are_refused(tmp_path):
    assert [table_format(f"x{s}") for s in (".parquet", ".CSV", ".npz")] == [
        "parquet", "csv", "npz"]
    with pytest.raises(OutputError, match="must end with .parquet or .csv or .npz"):
        table_format("x.txt")
    with pytest.raises(ValueError, match="different lengths"):
        write_table(tmp_path / "t.npz", {"a": [1, 2], "b": [1]})
    with pytest.raises(ValueError, match="also columns"):
        write_table(tmp_path / "t.npz", {"a": [1]}, {"a": "x"})
    assert list(tmp_path.iterdir()) == []


def test_missing_pyarrow_is_refused_up_front_naming_the_extra(tmp_path, no_pyarrow):
    target = tmp_path / "t.parquet"
    with pytest.raises(OutputError) as e:
        check_table_output(target, (".csv", ".parquet"))
    assert str(e.value) == (f"cannot write {str(target)!r}: Parquet needs pyarrow: "
                            f"{PARQUET_EXTRA} (or write a .csv file)")
    with pytest.raises(OutputError, match=r"fault-tolerance\[parquet\]"):
        write_table(target, COLUMNS)
    # the other formats need no extra
    assert check_table_output(tmp_path / "t.npz") == tmp_path / "t.npz"
    write_table(tmp_path / "t.csv", COLUMNS)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.csv"]


@pytest.mark.parametrize("command, argv, other", [
    ("rank", ["eq11-jacobian", "--orders", "3", "--samples", "16"], ".csv"),
    ("map", ["table2-7r", "--samples", "64"], ".npz"),
])
def test_parquet_without_pyarrow_fails_before_any_work(run_cli, tmp_path, monkeypatch,
                                                       no_pyarrow, command, argv, other):
    """The regression: rank ran the whole ranking, then failed with 'No module named pyarrow'."""
    import fault_tolerance.mapping
    import fault_tolerance.ranking

    def no_work(*args, **kwargs):
        raise AssertionError(f"{command} ran although its output cannot be written")

    package = {"rank": fault_tolerance.ranking, "map": fault_tolerance.mapping}[command]
    monkeypatch.setattr(package, command, no_work)
    monkeypatch.chdir(tmp_path)
    code, out, err = run_cli(command, *argv, "--out", "x.parquet")
    assert code == 2 and out == "" and err.startswith("error:") and err.count("\n") == 1, err
    assert err == (f"error: cannot write 'x.parquet': Parquet needs pyarrow: {PARQUET_EXTRA} "
                   f"(or write a {other} file)\n")
    assert list(tmp_path.iterdir()) == []


def test_rank_csv_and_npz_map_need_no_pyarrow(run_cli, tmp_path, no_pyarrow):
    code, _, err = run_cli("rank", "eq11-jacobian", "--orders", "3", "--samples", "16",
                           "--no-progress", "--out", str(tmp_path / "r.csv"))
    assert code == 0, err
    cols, meta = read_table(tmp_path / "r.csv")
    assert cols["rank"].tolist() == [1, 2, 3] and meta["schema"] == "fault-tolerance/rank/1"
    assert meta["samples"] == "16" and meta["score"] == "post_smin_mean"  # the default


def test_result_tables_are_what_the_files_hold(tmp_path):
    import fault_tolerance as ft

    res = ft.rank("eq11-jacobian", orders=3, samples=16)
    (columns,) = res.tables().values()
    assert list(columns)[:3] == ["rank", "index", "order"]
    assert columns["rank"] == [1, 2, 3] and len(columns["post_w_mean"]) == 3
    res.write(tmp_path / "r.csv")
    cols, meta = read_table(tmp_path / "r.csv")
    assert cols["order"].tolist() == columns["order"]
    assert meta == res.table_metadata()
    m = ft.map("table2-7r", samples=256, chunk_size=128)
    (voxels,) = m.tables().values()
    m.write(tmp_path / "m.npz")
    cols, meta = read_table(tmp_path / "m.npz")
    _same(cols, voxels)
    assert list(meta) == ["statistics"]
