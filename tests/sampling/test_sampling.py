"""fault_tolerance.sampling: the one joint-box rule, the one Sobol wrapper, the named seeds."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import fault_tolerance as ft
from fault_tolerance.configsearch.screen import screen
from fault_tolerance.errors import InputError
from fault_tolerance.mapping import map as ft_map
from fault_tolerance.sampling import (
    STREAMS,
    box_points,
    chunk_configurations,
    iter_start_points,
    joint_box,
    start_points,
    stream,
    unit_chunk,
)
from fault_tolerance.sampling import sobol as sobol_module
from fault_tolerance.sampling.sobol import sobol
from fault_tolerance.sampling.sobol_engine import SHIPPED_DIMENSIONS, ScrambledSobol

PACKAGE = Path(ft.__file__).parent


@pytest.fixture(scope="module")
def mixed(tmp_path_factory):
    """R limited, R unlimited, P limited, P unlimited (q0 = 0.3 m for the last)."""
    path = tmp_path_factory.mktemp("dh") / "mixed.csv"
    path.write_text(
        "# name: mixed\nalpha,a,theta,d,type,lower,upper\n"
        "1.2,0.5,0.3,0.2,R,-2,2.5\n"
        "0.7,0.4,-0.4,0.1,R,,\n"
        "1.9,0.2,0.8,0.1,P,0,0.5\n"
        "0.5,0.3,0.2,0.3,R,,\n"
        "0.9,0.1,0.1,0.3,P,,\n")
    return path


# ----------------------------------------------------------------- the joint box
def test_joint_box_rule(mixed):
    mech = ft.load(mixed, task="position")
    box = joint_box(mech)
    q0 = mech.q0
    np.testing.assert_array_equal(box.periodic, [False, True, False, True, False])
    np.testing.assert_array_equal(box.bounded, [True, False, True, False, False])
    np.testing.assert_allclose(box.lower, [-2, -np.pi, 0, -np.pi, q0[4] - 1.0])
    np.testing.assert_allclose(box.upper, [2.5, np.pi, 0.5, np.pi, q0[4] + 1.0])
    np.testing.assert_array_equal(mech.periodic, box.periodic)  # one rule
    free = joint_box(mech, limits=False)  # --no-limits: every limit ignored
    np.testing.assert_array_equal(free.periodic, [True, True, False, True, False])
    assert not free.bounded.any()
    np.testing.assert_allclose(free.lower[[2, 4]], q0[[2, 4]] - 1.0)
    assert box.scipy_bounds()[:2] == [(-2.0, 2.5), (None, None)]


def test_wrap_and_difference_are_batched(mixed):
    box = joint_box(ft.load(mixed, task="position"))
    q = np.array([[3.0, 3.5, 0.7, -4.0, 9.0], [-2.5, -np.pi, -0.1, np.pi, -9.0]])
    w = box.wrap(q)
    np.testing.assert_allclose(w[:, 0], [2.5, -2.0])  # clipped into [-2, 2.5]
    np.testing.assert_allclose(w[:, 1], [3.5 - 2 * np.pi, -np.pi])  # [-pi, pi)
    np.testing.assert_allclose(w[:, 2], [0.5, 0.0])
    np.testing.assert_allclose(w[:, 3], [-4.0 + 2 * np.pi, -np.pi])
    np.testing.assert_allclose(w[:, 4], [9.0, -9.0])  # unlimited slider: untouched
    np.testing.assert_array_equal(box.wrap(q[0]), w[0])
    d = box.difference(np.array([3.0, 3.0, 0.4, 3.0, 2.0]), np.array([-3.0, -3.0, 0.1, 3.0, -2.0]))
    np.testing.assert_allclose(d, [6.0, 6.0 - 2 * np.pi, 0.3, 0.0, 4.0])
    assert box.at_limits(np.array([2.5, 0.0, 0.25, 0.0, 5.0])).tolist() == [
        True, False, False, False, False]


@pytest.mark.slow
def test_map_and_search_sample_the_same_box(mixed):
    """An unlimited slider: search and map both sample q0 +- 1 m (map refused it before)."""
    mech = ft.load(mixed, task="position")
    box = joint_box(mech)
    res = ft_map(mixed, task="position", samples=256, chunk_size=128, voxel=0.2)
    np.testing.assert_array_equal(res.lower, box.lower)
    np.testing.assert_array_equal(res.upper, box.upper)
    qs = chunk_configurations(box.lower, box.upper, 0, 1, 128, 256)
    assert np.all((qs >= box.lower) & (qs <= box.upper))
    found = ft.search(mech, starts=3, seed=0, screen=256, robust_radius=0)
    q = found.q
    assert np.all(q[box.bounded] >= box.lower[box.bounded] - 1e-12)
    assert np.all(q[box.bounded] <= box.upper[box.bounded] + 1e-12)
    assert np.all(np.abs(q[box.periodic]) <= np.pi)


# ----------------------------------------------------------------- seeds
def test_streams_are_spawned_children_of_the_seed():
    """stream(s, name, *i) is SeedSequence(s)'s child at (STREAMS[name], *i)."""
    s = 2**70 + 3  # seeds of any size
    child = np.random.SeedSequence(s).spawn(STREAMS["map"] + 1)[STREAMS["map"]].spawn(6)[5]
    assert np.array_equal(stream(s, "map", 5).generate_state(4), child.generate_state(4))
    assert len(set(STREAMS.values())) == len(STREAMS)  # one number per name
    states = {tuple(stream(0, name).generate_state(2)) for name in STREAMS}
    assert len(states) == len(STREAMS)
    with pytest.raises(InputError, match="unknown random stream 'search.start'"):
        stream(0, "search.start")


def test_no_additive_seed_offsets_and_one_sobol():
    """Seeds come from streams: no ``seed + 7919``; scipy's Sobol appears in sobol.py only
    (the fallback above the shipped dimensions)."""
    offset = re.compile(r"\bseed\)?\s*\+\s*(\d|len\(|1\b)")  # seed + 7919, seed + len(..)
    for path in PACKAGE.rglob("*.py"):
        text = path.read_text(encoding="utf-8")
        assert not offset.search(text), f"{path}: {offset.search(text).group(0)}"
        if path.name != "sobol.py":
            assert "qmc.Sobol" not in text, path


# ----------------------------------------------------------------- Sobol
def test_sobol_prefixes_slices_and_balance():
    seq = stream(4, "search.screen")
    a = sobol(5, 256, seq)
    np.testing.assert_array_equal(sobol(5, 100, seq), a[:100])
    np.testing.assert_array_equal(sobol(5, 56, seq, start=200), a[200:])
    # the first 2^k points of a scrambled Sobol sequence: one per interval of width 2^-k
    for dim in range(5):
        assert np.array_equal(np.sort(np.floor(a[:, dim] * 256)), np.arange(256))
        assert np.array_equal(np.sort(np.floor(a[128:, dim] * 128)), np.arange(128))
    assert not np.array_equal(a, sobol(5, 256, stream(5, "search.screen")))
    np.testing.assert_array_equal(unit_chunk(5, 4, 2, 64), sobol(5, 64, stream(4, "map", 2)))


@pytest.mark.parametrize("dim,start,count", [
    (1, 0, 8), (7, 0, 1000), (7, 12345, 777), (12, 2**20 + 3, 100), (30, 0, 4096),
    (SHIPPED_DIMENSIONS, 7, 33), (3, 5, 0),
    pytest.param(2, 2**30 - 5, 5, marks=pytest.mark.slow)])  # scipy steps to 2^30 one by one
def test_sobol_engine_is_scipys_sequence_bit_for_bit(dim, start, count):
    """The numpy generator against scipy.stats.qmc.Sobol (imported here only): the same
    points, bit for bit, for prefixes, fast-forwards, high dimensions and the last points."""
    import warnings

    from scipy.stats import qmc

    seeds = stream(11, "map", dim, start)
    fresh = np.random.SeedSequence(seeds.entropy, spawn_key=seeds.spawn_key)
    want = qmc.Sobol(dim, scramble=True, rng=np.random.default_rng(fresh))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        want = (want.fast_forward(start) if start else want).random(count)
    got = sobol(dim, count, seeds, start=start)
    assert got.dtype == np.float64 and got.shape == (count, dim)
    np.testing.assert_array_equal(got, want)
    again = np.random.SeedSequence(seeds.entropy, spawn_key=seeds.spawn_key)  # unspawned
    engine = ScrambledSobol(dim, np.random.default_rng(again))
    np.testing.assert_array_equal(engine.fast_forward(start).random(count), want)


@pytest.mark.slow
def test_no_command_imports_scipy_stats():
    """analyze, map, rank and search run without importing scipy.stats (1.3-1.8 s)."""
    import subprocess
    import sys

    code = (
        "import sys, contextlib, io\n"
        "from fault_tolerance.cli import main\n"
        "for argv in (['analyze', 'panda', '--json'], ['map', 'table2-7r', '--samples', '300'],"
        " ['rank', 'table2-7r', '--orders', '2', '--samples', '64'],"
        " ['search', 'table2-7r', '--starts', '2', '--screen', '64']):\n"
        "    with contextlib.redirect_stdout(io.StringIO()):\n"
        "        assert main(argv) == 0, argv\n"
        "    assert 'scipy.stats' not in sys.modules, argv\n")
    # a subprocess: the point is a fresh interpreter's sys.modules
    subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, timeout=300)


def test_a_long_stream_continues_with_a_new_scrambling(monkeypatch):
    monkeypatch.setattr(sobol_module, "SOBOL_BLOCK", 64)
    monkeypatch.setattr(sobol_module, "DRAW", 16)
    it = sobol_module.iter_sobol(3, 9, "search.starts")
    drawn = np.vstack([next(it) for _ in range(6)])  # 96 points: block 0, then block 1
    np.testing.assert_array_equal(drawn[:64], sobol(3, 64, stream(9, "search.starts", 0)))
    np.testing.assert_array_equal(drawn[64:], sobol(3, 32, stream(9, "search.starts", 1)))


def test_lazy_start_points_equal_the_materialized_ones():
    mech = ft.load("table2-7r")
    box = joint_box(mech)
    a = start_points(box, 700, 3, mech.q0)
    b = np.array(list(iter_start_points(box, 700, 3, mech.q0)))
    assert np.array_equal(a, b) and np.array_equal(a[0], box.wrap(mech.q0))
    it = iter_start_points(box, 10**20, 3, None)  # past sys.maxsize: drawn lazily
    first = np.array([next(it) for _ in range(5)])
    assert np.array_equal(first, start_points(box, 5, 3, None))


def test_the_two_screening_stages_are_one_sobol_set(load_robot):
    mech = load_robot("table2-7r")
    box = joint_box(mech)
    one = screen(mech, box, 64, 11, (1,))
    two = screen(mech, box, 64, 11, (1,), start=64)
    np.testing.assert_array_equal(np.vstack([one.q, two.q]), box_points(box, 128, 11,
                                                                         "search.screen"))


def test_map_chunks_are_the_map_stream(mixed):
    box = joint_box(ft.load(mixed, task="position"))
    qs = chunk_configurations(box.lower, box.upper, 6, 2, 32, 80)  # the last, short chunk
    assert qs.shape == (16, 5)
    np.testing.assert_allclose(qs, box.scale(sobol(5, 16, stream(6, "map", 2))), rtol=0,
                               atol=1e-15)
    with pytest.raises(InputError, match="past the end"):
        chunk_configurations(box.lower, box.upper, 6, 3, 32, 80)
