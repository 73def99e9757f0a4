"""QA pass: rank's exact 5 % quantiles in bounded memory; huge sample counts refused up front."""

from __future__ import annotations

import json
import tracemalloc
from pathlib import Path

import numpy as np
import pytest

from fault_tolerance.errors import ProblemTooLarge
from fault_tolerance.ranking import rank
from fault_tolerance.ranking.measures import finalize, keep_count, merge, reduce_block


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


def test_running_merge_is_the_exact_quantile_and_the_exact_mean():
    rng = np.random.default_rng(3)
    values = rng.random((2, 1000, 5))
    values[0, ::7, 2] = np.nan
    singular = np.isnan(values[..., 2])
    k = keep_count(1000)
    parts = [reduce_block(values[:, i: i + 64], singular[:, i: i + 64], k)
             for i in range(0, 1000, 64)]
    acc = parts[0]
    for p in parts[1:]:
        acc = merge([acc, p])
    got = finalize(acc)
    assert np.array_equal(got, finalize(merge(parts)), equal_nan=True)
    for c in range(2):
        for q in range(5):
            v = values[c, :, q]
            v = v[~np.isnan(v)]
            assert got[c, 2 * q] == pytest.approx(v.mean(), rel=1e-12)
            assert got[c, 2 * q + 1] == pytest.approx(np.quantile(v, 0.05), rel=1e-12)


@pytest.mark.slow
def test_quantile_state_does_not_grow_with_the_number_of_sample_blocks():
    # Before: every sample block's k smallest values (k = 5 % of all samples) waited for
    # one merge, O(samples^2 / block) memory: 225 MB peak at 200,000 samples in blocks of
    # 1024. Same property, small: 8 and 64 blocks of 64 samples. Waiting for one merge
    # (the old driver, checked by hand) grows the peak by 1.18 MB from 512 to 4096 samples;
    # merging as blocks arrive grows it by the k smallest values alone (0.03 MB).
    rank("eq11-jacobian", orders=1, samples=128, sample_block=64)  # imports and caches
    peaks = []
    for samples in (512, 4096):
        tracemalloc.start()
        try:
            rank("eq11-jacobian", orders=1, samples=samples, sample_block=64)
            peaks.append(tracemalloc.get_traced_memory()[1])
        finally:
            tracemalloc.stop()
    assert peaks[1] - peaks[0] < 0.3 * 2**20, peaks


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


def test_dh_out_dir_unwritable_or_orphan_is_refused_before_work(run_cli, tmp_path):
    code, out, err = run_cli("rank", "eq11-jacobian", "--orders", "2", "--samples", "50",
                             "--dh-out-dir", "/proc", "--no-progress")
    assert code == 2 and err.startswith("error: cannot write '/proc/rank01-cand0000.csv'")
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
