"""``fault-tolerance rank``: JSON contract, tables written and re-analyzed, outputs, errors."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from fault_tolerance.errors import ProblemTooLarge
from fault_tolerance.ranking import rank
from fault_tolerance.ranking.settings import RankSettings
from tests.helpers import expect_error


def test_help_has_examples(run_cli):
    code, out, _ = run_cli("rank", "--help")
    assert code == 0 and "examples:" in out and "--orders all" in out


@pytest.mark.slow
def test_rank_json_and_outputs(run_cli, tmp_path):
    out_csv, plot, html = tmp_path / "r.csv", tmp_path / "f.png", tmp_path / "c.html"
    code, out, err = run_cli(
        "rank", "--n", "7", "--orders", "6", "--samples", "32", "--top", "2", "--json",
        "--out", str(out_csv), "--plot", str(plot), "--dh-out-dir", str(tmp_path),
        "--view-index", "3", "--html", str(html),
    )
    assert code == 0, err
    d = json.loads(out)
    assert d["schema"] == "fault-tolerance/rank/1" and d["candidates"] == 6
    lvl = d["failures"][0]
    assert lvl["f"] == 1 and lvl["worst"] == pytest.approx(1 / np.sqrt(7), abs=1e-9)
    assert lvl["bound"] == pytest.approx(1 / np.sqrt(7)) and lvl["worst_joints"]
    assert d["design_check"] <= 1e-9
    assert [r["rank"] for r in d["top"]] == [1, 2]
    assert d["top"][0]["post_smin_mean"] >= d["top"][1]["post_smin_mean"]  # the default score
    lines = out_csv.read_text().splitlines()
    assert lines[0].startswith("# schema: fault-tolerance/rank/1") and len(lines) == 2 + 6
    assert plot.stat().st_size > 1000 and html.read_text().lstrip().startswith("<!DOCTYPE html")
    assert "design-7r-candidate3" in html.read_text()
    tables = sorted(tmp_path.glob("rank0*-cand*.csv"))
    assert len(tables) == 2
    code, out, err = run_cli("analyze", str(tables[0]), "--json")
    assert code == 0, err
    a = json.loads(out)
    assert a["failures"][0]["worst"] == pytest.approx(1 / np.sqrt(7), abs=1e-9)


def test_rank_parquet(run_cli, tmp_path):
    pq = pytest.importorskip("pyarrow.parquet")
    out = tmp_path / "r.parquet"
    code, _, err = run_cli("rank", "eq11-jacobian", "--orders", "3", "--samples", "16",
                           "--out", str(out))
    assert code == 0, err
    t = pq.read_table(out)
    assert t.num_rows == 3 and "rho1_q05" in t.column_names
    assert t.schema.metadata[b"schema"] == b"fault-tolerance/rank/1"


@pytest.mark.parametrize(
    "argv, words",
    [
        (["--orders", "x"], "--orders must be"),
        (["--orders", "2", "--out", "r.txt"], "must end with"),
        (["--orders", "2", "--failures", "2"],
         "--failures must be <= 1 (n - m = 1: more failures leave"),
        (["--orders", "2", "--dh-out-dir", "nope/deeper/"], "parent directory"),
        (["--orders", "2", "--out", "r.csv", "--dh-out-dir", "r.csv"], "name the same path"),
        (["--orders", "2", "--view-index", "1"], "go together"),
        # stop 40's audit: "candidate index must be in 0..1", the flag unnamed
        (["--orders", "2", "--view-index", "7", "--html", "v.html"],
         "error: --view-index must be a candidate index in 0..1, got 7"),
        (["--orders", "2", "--score", "speed"], "unknown measure"),
        # stop 40's note: an empty --score or --pareto was read as the default
        (["--orders", "2", "--score", ""], "unknown measure ''; measures: "),
        (["--orders", "2", "--pareto", ""], "--pareto needs two measures X,Y, got ''"),
    ],
)
def test_rank_errors(run_cli, tmp_path, monkeypatch, argv, words):
    monkeypatch.chdir(tmp_path)
    code, out, err = run_cli("rank", "eq11-jacobian", "--samples", "4", *argv)
    assert code == 2 and err.startswith("error:") and words in err, err
    assert out == "" and not list(tmp_path.iterdir())  # refused before any work or file
    assert "Traceback" not in err and out == ""
    assert not list(tmp_path.iterdir())  # no partial output


def test_rank_source_errors(run_cli):
    code, _, err = run_cli("rank", "--samples", "4")
    assert code == 2 and "SOURCE" in err
    code, _, err = run_cli("rank", "table1-gsp7", "--orders", "2", "--samples", "4")
    assert code == 2 and err.startswith("error:")


@pytest.mark.slow
def test_rank_design_json_with_signs(run_cli, tmp_path):
    code, out, err = run_cli("design", "--n", "7", "--json")
    assert code == 0, err
    src = tmp_path / "d7.json"
    src.write_text(out)
    code, out, err = run_cli("rank", str(src), "--orders", "3", "--signs", "--samples", "8",
                             "--json")
    assert code == 0, err
    d = json.loads(out)
    assert (d["source"], d["candidates"], d["generated"]) == ("d7", 3, 3 * 64)
    assert all(r["duplicates"] == 63 for r in d["top"])  # every sign pattern is equivalent
    assert d["failures"][0]["worst"] == pytest.approx(1 / np.sqrt(7), abs=1e-9)


# ------------------------------------------------------------------ sizes, written tables and names
def test_a_binary_design_json_is_named_as_not_utf8(run_cli, tmp_path):
    """Stop 40's audit: the codec's "'utf-8' codec can't decode byte 0xb1 in position 3"."""
    path = tmp_path / "d.json"
    path.write_bytes(bytes([0x7b, 0x0a, 0x20, 0xb1, 0x00]))
    assert expect_error(run_cli, "rank", str(path)) == (
        f"error: cannot read the design JSON {str(path)!r}: it is not UTF-8 text (byte 3 is "
        "0xb1: binary data or another encoding); give a design result's JSON (what the design "
        "command writes as JSON)")


def test_huge_failures_are_refused_against_the_source_at_once(run_cli):
    """Stop 40's audit: rank --failures 1e9 built 10^9 measure names before the source's
    K <= n check (it hung)."""
    assert expect_error(run_cli, "rank", "--n", "7", "--orders", "3", "--samples", "50",
                        "--failures", "1e9") == (
        "error: --failures must be <= 7 (cannot fail 1000000000 of 7 joints), got 1000000000")
    assert RankSettings(max_failures=10**400).max_failures == 10**400  # the source refuses it


def test_huge_samples_refused_with_the_largest_that_fits(run_cli):
    # Before: "error: out of memory; ask for less (fewer failures, starts or joints)".
    code, out, err = run_cli("rank", "eq11-jacobian", "--orders", "5", "--samples",
                             "100000000000000")
    assert code == 2 and out == ""
    assert err.startswith("error: --samples = 100,000,000,000,000 would hold")
    assert "use --samples <= " in err
    with pytest.raises(ProblemTooLarge) as info:
        rank("eq11-jacobian", orders=1, samples=10**9)
    assert info.value.parameter == "samples" and info.value.limit < 10**9
    assert "--" not in str(info.value)


def test_dh_out_dir_is_created_and_its_tables_analyze_to_the_design_rho(run_cli, tmp_path):
    # Before: the --help example '--dh-out-dir best8/' failed unless best8/ existed.
    out_dir = tmp_path / "best"
    code, out, err = run_cli("rank", "eq11-jacobian", "--orders", "4", "--samples", "100",
                             "--top", "2", "--dh-out-dir", str(out_dir), "--json",
                             "--no-progress")
    assert code == 0, err
    d = json.loads(out)
    files = sorted(out_dir.glob("rank*.csv"))
    assert len(files) == 2
    res = rank("eq11-jacobian", orders=4, samples=100)
    for r, path in enumerate(files):
        c = int(res.ranking[r])
        assert path.name == f"rank{r + 1:02d}-cand{c:04d}.csv"
        code, out2, err = run_cli("analyze", str(path), "--json")
        assert code == 0, err
        a = json.loads(out2)
        assert a["failures"][0]["worst"] == pytest.approx(res.design_rho[c, 0], abs=1e-9)
        assert a["failures"][0]["bound"] == pytest.approx(d["failures"][0]["bound"])


@pytest.mark.slow
def test_dh_out_dir_names_carry_the_tables_rank_under_grouped_scores(run_cli, tmp_path):
    # stop 37's audit: a reversed pair shares a rank in the table, but the files were
    # numbered 1, 2, 3, 4 and the second of a pair said "rank 2"
    out_dir = tmp_path / "grp"
    code, out, err = run_cli("rank", "eq11-jacobian", "--orders", "24", "--samples", "16",
                             "--score", "post_w_mean", "--top", "4", "--dh-out-dir",
                             str(out_dir), "--json", "--no-progress")
    assert code == 0, err
    res = rank("eq11-jacobian", orders=24, samples=16, score="post_w_mean")
    assert res.grouped
    want = sorted(f"rank{row['rank']:02d}-cand{row['index']:04d}.csv" for row in res.rows(4))
    assert sorted(p.name for p in out_dir.glob("rank*.csv")) == want
    for row in res.rows(4):
        head = (out_dir / f"rank{row['rank']:02d}-cand{row['index']:04d}.csv").read_text()
        assert head.startswith(f"# rank {row['rank']} of 24 by post_w_mean")


def test_dh_out_dir_unwritable_or_orphan_is_refused_before_work(run_cli, tmp_path):
    code, out, err = run_cli("rank", "eq11-jacobian", "--orders", "2", "--samples", "50",
                             "--dh-out-dir", "/proc", "--no-progress")
    assert code == 2 and err.startswith("error: --dh-out-dir '/proc' cannot be written: "), err
    code, out, err = run_cli("rank", "eq11-jacobian", "--orders", "2", "--samples", "50",
                             "--dh-out-dir", str(tmp_path / "a" / "b"), "--no-progress")
    assert code == 2 and "parent directory" in err and not (tmp_path / "a").exists()


@pytest.mark.parametrize("value", ["nan", "inf"])
def test_non_finite_tip_length_names_the_flag(run_cli, value):
    # Before: "error: the Jacobian has non-finite entries (NaN or infinity)".
    code, out, err = run_cli("rank", "eq11-jacobian", "--orders", "2", "--samples", "50",
                             "--tip-length", value, "--no-progress")
    assert code == 2 and out == ""
    assert err.startswith("error: --tip-length must be a finite length, got ")


def test_markup_and_escapes_in_the_source_name_print_literally(run_cli, tmp_path):
    # Before: rich.errors.MarkupError traceback from the table title.
    import fault_tolerance

    data = Path(fault_tolerance.__file__).parent / "robot" / "data"
    table = (data / "table2-7r.csv").read_text().splitlines()
    body = [line for line in table if not line.startswith("# name")]
    path = tmp_path / "evil.csv"
    path.write_text("\n".join(["# name: [/red][link=x]evil\x1b[31m", *body]) + "\n")
    code, out, err = run_cli("rank", str(path), "--orders", "2", "--samples", "50",
                             "--no-progress")
    assert code == 0, err
    assert "rank [/red][link=x]evil\\x1b[31m: 2 candidates" in out
    assert "\x1b" not in out


def test_samples_accepts_scientific_notation(run_cli):
    code, out, err = run_cli("rank", "eq11-jacobian", "--orders", "2", "--samples", "1e2",
                             "--no-progress", "--json")
    assert code == 0, err
    assert json.loads(out)["samples"] == 100
    code, _, err = run_cli("rank", "eq11-jacobian", "--samples", "1.5")
    assert code == 2 and "expected a whole number" in err
