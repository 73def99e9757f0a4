"""Issue 27, classes 2 and 3: every command estimates its work and honours its time limit.

Before (issue 27): ``map --samples 1e12`` ran on (46 days at the measured rate), ``rank``
with 10 columns started 3.6 M candidates, 12 columns with ``--orders 1e8`` and 30 columns
with ``--signs`` spent gigabytes before anything was said, and ``search --time-limit 3`` ran
15.7 s (``--tradeoff``) and 30.8 s (a 200-row DH table). Each limit is tested just below and
just above it; the measured cost is replaced by a fixed one where the boundary must be exact.
"""

from __future__ import annotations

import json
import math
import time

import numpy as np
import pytest

import fault_tolerance as ft
from fault_tolerance.core.validate import check_problem_size
from fault_tolerance.engine import budget
from fault_tolerance.errors import DesignError, ModelError, ProblemTooLarge
from fault_tolerance.ranking import estimate as rank_estimate
from fault_tolerance.ranking.candidates import MAX_CANDIDATES, check_candidate_count
from fault_tolerance.robot.loaders.checks import MAX_JOINTS, check_joint_count
from tests.helpers import expect_error, random_dh_table, write


def one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    return lines[0]


@pytest.fixture
def fixed_cost(monkeypatch):
    """The pilot's measured cost replaced by ``cost`` CPU seconds per unit (exact limits)."""

    def set_cost(cost: float) -> None:
        monkeypatch.setattr(budget, "pilot_cost", lambda *a, **k: cost)
        monkeypatch.setattr(rank_estimate, "pilot_cost", lambda *a, **k: cost)

    return set_cost


def test_map_work_just_below_and_just_above_the_limit(run_cli, fixed_cost):
    fixed_cost(1e-3)  # 1 ms per configuration: --max-work 2 holds 2,000 of them
    argv = ("map", "table2-7r", "--chunk-size", "512", "--voxel", "0.3", "--no-progress",
            "--max-work", "2", "--json")
    code, out, err = run_cli(*argv, "--samples", "2000")
    assert code == 0, err
    assert json.loads(out)["samples"] == 2000
    code, out, err = run_cli(*argv, "--samples", "2001")
    assert code == 2 and out == ""
    line = one_line(err)
    assert line.startswith("error: a map of 2,001 configurations would take about 2 s of CPU")
    assert "ask for --samples <= 2,000" in line and "--time-limit SECONDS" in line
    assert "--max-work" in line


def test_rank_work_just_below_and_just_above_the_limit(run_cli, fixed_cost):
    fixed_cost(1e-3)  # 99 samples + the dedupe key: 0.1 s per candidate; 1 s holds 10
    argv = ("rank", "eq11-jacobian", "--samples", "99", "--no-progress", "--max-work", "1",
            "--json")
    code, out, err = run_cli(*argv, "--orders", "10")
    assert code == 0, err
    assert json.loads(out)["candidates"] == 10
    code, out, err = run_cli(*argv, "--orders", "11")
    assert code == 2 and out == ""
    line = one_line(err)
    assert line.startswith("error: ranking 11 candidates x 99 samples would take about 1.1 s")
    assert "ask for --orders <= 10 or fewer samples" in line


def test_the_default_limit_refuses_days_of_map_and_rank(run_cli):
    # the measured cost, not a fixed one: a trillion configurations are days at any rate
    code, out, err = run_cli("map", "table2-7r", "--samples", "1e12", "--no-progress")
    assert code == 2 and out == ""
    line = one_line(err)
    assert "configurations would take about" in line and " days of CPU time" in line
    assert f"more than the limit of {budget.duration(budget.MAX_WORK)}" in line
    with pytest.raises(ProblemTooLarge) as e:
        ft.map("table2-7r", samples=10**12)
    assert e.value.parameter == "samples" and 0 < e.value.limit < 10**12
    assert "--" not in str(e.value) and "max_work=3600" in str(e.value)


def test_counts_past_a_float_are_refused_in_one_short_line(run_cli, fixed_cost):
    """Stop 40's audit: ``map --samples 1e400`` ended in OverflowError (count x cost), with
    ``--time-limit`` (no estimate) ``--samples 1e20`` overflowed the chunk range, ``rank
    --samples 1e400`` ended in numpy's TypeError, and ``path --stations 1e400`` printed 400
    digits."""
    fixed_cost(1e-3)
    map_argv = ("map", "planar3r", "--task", "planar-position", "--no-progress")
    for extra in ((), ("--time-limit", "5")):
        assert expect_error(run_cli, *map_argv, "--samples", "1e400", *extra) == (
            "error: --samples = about 10^400 is more than the 9,007,199,254,740,992 supported "
            "(2^53, exact in the floats of the statistics; at a microsecond each, 285 years); "
            "use --samples <= 9,007,199,254,740,992")
    expect_error(run_cli, *map_argv, "--samples", "1e20", "--time-limit", "5",
                 match="error: --samples = 100,000,000,000,000,000,000 is more than the")
    line = expect_error(run_cli, *map_argv, "--samples", "1e15", match=(
        "error: a map of 1,000,000,000,000,000 configurations would take about 3.17e+04 "
        "years of CPU time"))
    assert "ask for --samples <= 3,600,000" in line
    assert budget.Estimate(10**400, 1e-3, "units").seconds == math.inf
    line = expect_error(run_cli, "rank", "eq11-jacobian", "--samples", "1e400",
                        match="error: --samples = about 10^400 would hold more than ")
    assert line.endswith("use --samples <= 89,478,460")
    line = expect_error(run_cli, "path", "planar3r", "--task", "planar-position", "--line",
                        "1.2,0.5", "1.3,0.6", "--stations", "1e400")
    assert line == ("error: --stations = about 10^400 is more than the 1,000,000 a path "
                    "supports (a plan samples the self-motion manifold of every station); use "
                    "--stations <= 1,000,000")


@pytest.mark.slow
def test_the_measured_estimate_is_near_the_real_cost(monkeypatch):
    # the pilot's estimate against the work it predicts (the CPU of the map itself)
    import fault_tolerance.engine.options as engine_options

    caught = []
    real = engine_options.check_work

    def spy(estimate, *args, **kwargs):
        caught.append(estimate)
        return real(estimate, *args, **kwargs)

    monkeypatch.setattr(engine_options, "check_work", spy)
    t0 = time.process_time()
    ft.map("panda", samples=2**17, voxel=0.2, min_manipulability=0.0)
    spent = time.process_time() - t0
    (estimate,) = caught
    assert estimate.count == 2**17
    assert spent / 20 < estimate.seconds < 20 * spent, (estimate, spent)


def test_rank_counts_its_candidates_before_generating_them():
    # 12 columns --orders 1e8; 30 columns --signs: refused before any allocation
    with pytest.raises(ProblemTooLarge, match="use orders <= 5,000,000") as e:
        check_candidate_count(12, 10**8, False)
    assert e.value.count == 10**8 and e.value.parameter == "orders"
    with pytest.raises(ProblemTooLarge, match="536,870,912 sign patterns"):
        check_candidate_count(30, 1, True)
    assert check_candidate_count(12, MAX_CANDIDATES, False) == MAX_CANDIDATES
    with pytest.raises(ProblemTooLarge):
        check_candidate_count(12, MAX_CANDIDATES + 1, False)
    assert check_candidate_count(10, "all", False) == 3_628_800  # 10! fits the count,
    with pytest.raises(ProblemTooLarge, match=r"11! = 39,916,800 orders"):
        check_candidate_count(11, "all", False)


def test_rank_of_ten_columns_is_refused_by_its_estimate(run_cli):
    # ... but not the work: 3.6 M candidates x 2000 samples are days of CPU
    rng = np.random.default_rng(0)
    d = rng.standard_normal((10, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    J = np.vstack([d.T, np.cross(rng.standard_normal((10, 3)), d).T])
    with pytest.raises(ProblemTooLarge, match=r"ranking 3,628,800 candidates x 2,000 samples"):
        ft.rank(J, samples=2000)


def test_analyze_subsets_just_below_and_just_above_the_limit():
    total = 30 + 435 + 4060  # C(30, 1) + C(30, 2) + C(30, 3)
    check_problem_size(30, 6, 3, limit=total)
    with pytest.raises(ProblemTooLarge, match="use max_failures <= 2"):
        check_problem_size(30, 6, 3, limit=total - 1)


def test_theory_levels_and_joints_just_below_and_just_above_the_limits():
    from fault_tolerance.core.theory import MAX_JOINTS as THEORY_JOINTS
    from fault_tolerance.core.theory import MAX_LEVELS

    assert len(ft.theory(MAX_LEVELS + 6, 6, MAX_LEVELS).levels) == MAX_LEVELS
    with pytest.raises(ProblemTooLarge):
        ft.theory(MAX_LEVELS + 7, 6, MAX_LEVELS + 1)
    assert ft.theory(THEORY_JOINTS, 6, 1).n == 2**53
    with pytest.raises(DesignError, match="at most 2\\^53"):
        ft.theory(THEORY_JOINTS + 1, 6, 1)


def test_model_joints_just_below_and_just_above_the_limit(run_cli, tmp_path, monkeypatch):
    check_joint_count(MAX_JOINTS, "a model")
    with pytest.raises(ModelError, match=f"at most {MAX_JOINTS} are supported"):
        check_joint_count(MAX_JOINTS + 1, "a model")
    # a 500-joint URDF: refused from the XML, before Pinocchio builds anything (before:
    # 6 GB in Pinocchio's data)
    import pinocchio

    monkeypatch.setattr(pinocchio, "buildModelFromUrdf", None)  # never reached
    n = 500
    links = "".join(f"<link name='l{k}'/>" for k in range(n + 1))
    joints = "".join(
        f"<joint name='j{k}' type='continuous'><parent link='l{k - 1}'/>"
        f"<child link='l{k}'/><axis xyz='0 0 1'/></joint>" for k in range(1, n + 1))
    path = tmp_path / "big.urdf"
    path.write_text(f"<robot name='big'>{links}{joints}</robot>")
    code, out, err = run_cli("analyze", str(path))
    assert code == 2 and out == ""
    assert "has 500 moving joints; at most 300 are supported" in one_line(err)
    assert "6.1 GiB" in err
    rows = "alpha,a,theta,d\n" + "0,0.1,0,0\n" * (MAX_JOINTS + 1)
    table = tmp_path / "long.csv"
    table.write_text(rows)
    with pytest.raises(ModelError, match="has 301 moving joints"):
        ft.load(str(table))


# ------------------------------------------------------------------ time limits
@pytest.mark.slow
def test_map_time_limit_gives_the_finished_prefix_labelled(run_cli):
    code, out, err = run_cli("map", "table2-7r", "--samples", "1e12", "--chunk-size", "4096",
                             "--voxel", "0.3", "--time-limit", "0.4", "--no-progress",
                             "--json")
    assert code == 0, err
    d = json.loads(out)
    assert d["timed_out"] is True and d["requested"] == 10**12
    assert d["samples"] >= 4096 and d["samples"] % 4096 == 0
    # the prefix is the map of that many samples, to the last digit
    full = ft.map("table2-7r", samples=d["samples"], chunk_size=4096, voxel=0.3).to_dict()
    assert full["timed_out"] is False
    for key in ("failures", "sigma_min", "manipulability", "workspace", "critical_fraction"):
        assert d[key] == full[key], key
    code, out, err = run_cli("map", "table2-7r", "--samples", "1000", "--no-progress")
    assert code == 0 and "time limit" not in out


@pytest.mark.slow
def test_rank_time_limit_keeps_the_first_candidates(run_cli, monkeypatch):
    # every candidate block takes at least 0.2 s, so a 0.3 s limit stops after one or two of
    # the 8 blocks however fast the kernel is (the compiled one ranks all 60 in 0.2 s)
    import time

    import fault_tolerance.ranking.run as rank_run

    real = rank_run.rank_task

    def slow_task(*args, **kwargs):
        time.sleep(0.2)
        return real(*args, **kwargs)

    monkeypatch.setattr(rank_run, "rank_task", slow_task)
    res = ft.rank("eq11-jacobian", orders=60, samples=2000, time_limit=0.3)
    assert res.timed_out and res.requested == 60 and 1 <= len(res) < 60
    monkeypatch.setattr(rank_run, "rank_task", real)
    full = ft.rank("eq11-jacobian", orders=60, samples=2000)
    assert not full.timed_out and full.requested == len(full) == 60
    C = len(res)
    assert np.array_equal(res.orders, full.orders[:C])
    assert np.array_equal(res.measures, full.measures[:C], equal_nan=True)
    doc = res.to_document()
    assert doc["timed_out"] is True and doc["requested"] == 60 and doc["candidates"] == C
    monkeypatch.setattr(rank_run, "rank_task", slow_task)
    code, out, err = run_cli("rank", "eq11-jacobian", "--orders", "60", "--time-limit", "0.3",
                             "--no-progress")
    assert code == 0, err
    assert "candidates were measured (a partial ranking)" in out


def test_a_time_limit_that_ends_before_the_first_chunk_is_an_error(run_cli):
    code, out, err = run_cli("map", "table2-7r", "--samples", "100000", "--time-limit",
                             "1e-9", "--no-progress")
    assert code == 2 and out == ""
    line = one_line(err)
    assert "the time limit (--time-limit 1e-09 s) ran out before the first chunk" in line
    assert "(--chunk-size 4096, say)" in line
    code, out, err = run_cli("map", "table2-7r", "--time-limit", "0", "--no-progress")
    assert code == 2 and "--time-limit must be a finite positive number of seconds" in err


@pytest.mark.slow
def test_search_time_limit_holds_for_a_long_arm(tmp_path):
    # Before: the first screening chunk (10,000 configurations of a 200-joint arm, 10 s)
    # ran whole, whatever the time limit.
    path = tmp_path / "arm150.csv"
    path.write_text(random_dh_table(150, seed=1))
    mech = ft.load(str(path))
    t0 = time.perf_counter()
    res = ft.search(mech, max_failures=1, time_limit=1.0)
    spent = time.perf_counter() - t0
    assert res.timed_out and spent < 3.0, spent


@pytest.mark.slow
def test_tradeoff_time_limit_is_for_the_whole_curve(run_cli):
    # Before: each of the 8 points got the whole limit (and the CLI passed none at all).
    ft.tradeoff(ft.load("panda", geometry=False), time_limit=3)  # imports, caches
    t0 = time.perf_counter()
    code, out, err = run_cli("search", "panda", "--tradeoff", "--time-limit", "3", "--json",
                             "--quiet")
    spent = time.perf_counter() - t0
    assert code == 0, err
    assert spent < 5, spent  # before: 15.7 s


# ------------------------------------------------------------------ time limits on the command line
@pytest.mark.slow
def test_time_limit_bounds_a_100_joint_search(run_cli, tmp_path):
    path = write(tmp_path, "arm100.csv", random_dh_table(100, seed=0))
    code, out, err = run_cli("search", path, "--time-limit", "1", "--quiet", "--json")
    assert code == 0, err
    d = json.loads(out)
    # stopped by the limit with a regular configuration (before: 54 s, or a singular one)
    assert d["timed_out"] and d["starts"] < d["requested_starts"]
    assert d["failures"][0]["worst"] > 0 and len(d["q"]) == 100


@pytest.mark.slow
def test_design_time_limit_and_progress(run_cli):
    from fault_tolerance.design import design_robot

    calls = []
    d = design_robot(30, 6, 2, time_limit=0.5, starts=2,
                     progress=lambda done, total, **info: calls.append(
                         (info["stage"], done, total)))
    assert d.null_space.timed_out and "time limit reached" in d.null_space.message
    assert ("null space", 1, 2) in calls
    assert ("null space", 2, 2) not in calls  # the start the deadline skipped is not "done"
    assert d.to_dict()["timed_out"] is True
    with pytest.raises(ft.DesignError, match="time_limit must be a finite positive"):
        design_robot(8, time_limit=0)


# ------------------------------------------------------------------ an infinite time limit
def test_infinite_time_limit_is_not_called_non_positive(run_cli, table2):
    for argv in (("search", "table2-7r"), ("design", "--n", "8")):
        line = expect_error(run_cli, *argv, "--time-limit", "inf")
        assert "--time-limit must be a finite positive number of seconds, got inf" in line
        assert "omit --time-limit for no limit" in line
    with pytest.raises(ft.InputError, match="finite positive.*omit time_limit"):
        ft.search(table2, time_limit=math.inf)
    with pytest.raises(ft.DesignError, match="finite positive.*omit time_limit"):
        ft.design_robot(8, time_limit=math.inf)
