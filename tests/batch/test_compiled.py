"""The fused compiled kernel (numba) against the numpy kernel, its reference and fallback.

The numpy kernel is the reference: on 10^5 random configurations of Panda, table4-8r and a
random 6 x 12 stack the compiled kernel gives rho to 1e-12 and sigma_min, w to 1e-11
relative (in practice rho, w and the worst subsets bit for bit, sigma_min to ~5e-13), the
same singular members, and the members it does not decide itself (non-finite, zero rows,
extreme row norms, singular, the rank test's band) are the numpy kernel's exactly.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import fault_tolerance as ft
from fault_tolerance.batch import compiled
from fault_tolerance.batch import kernel as batch_kernel
from fault_tolerance.errors import InputError

pytestmark = pytest.mark.skipif(not compiled.available(), reason="numba is not installed")

_FIXTURE = {"panda": "panda", "table2-7r": "table2", "table4-8r": "table4"}


def _configurations(mech, count: int, seed: int) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-np.pi, np.pi, size=(count, mech.n))


def _assert_same_contract(got, want, rho_atol=1e-12, rel=1e-11):
    """The compiled result against the numpy kernel's (the tolerances of issue 26)."""
    np.testing.assert_array_equal(got.singular, want.singular)
    np.testing.assert_allclose(got.worst, want.worst, atol=rho_atol, rtol=0)
    np.testing.assert_allclose(got.rho1, want.rho1, atol=rho_atol, rtol=0)
    np.testing.assert_allclose(got.sigma_min, want.sigma_min, rtol=rel, atol=0)
    np.testing.assert_allclose(got.manipulability, want.manipulability, rtol=rel, atol=0)
    np.testing.assert_array_equal(got.bounds, want.bounds)
    differ = got.worst_subset != want.worst_subset
    # a different worst subset only at a tie to rounding (none on these samples)
    assert not differ.any(), f"{int(differ.sum())} worst subsets differ"


@pytest.mark.slow
@pytest.mark.parametrize("name,K", [("panda", 1), ("table4-8r", 2), ("random6x12", 3)])
def test_compiled_kernel_matches_numpy_on_1e5(name, K, request):
    """10^5 configurations: configurations -> worst case through the fused kernel (the
    robots) or the stack kernel (the random 6 x 12), against the numpy kernel."""
    if name == "random6x12":
        J = np.random.default_rng(5).normal(size=(100_000, 6, 12))
        want = batch_kernel.worst_case_jacobians(J, K)
        got = compiled.worst_case_stack(J, K)
    else:
        mech = request.getfixturevalue(_FIXTURE[name])
        qs = _configurations(mech, 100_000, 3)
        with compiled.use_kernel("numpy"):
            want = ft.worst_case(mech, qs, K, tip_positions=True)
        with compiled.use_kernel("numba"):
            got = ft.worst_case(mech, qs, K, tip_positions=True)
        np.testing.assert_array_equal(got.tip_positions, want.tip_positions)
    _assert_same_contract(got, want)
    assert np.isfinite(got.sigma_min).all()


@pytest.mark.slow
def test_compiled_members_it_cannot_decide_are_the_numpy_kernels(table4):
    """Planted singular, zero-row, non-finite, extreme-norm and near-singular members go to
    the numpy kernel: their every field is the numpy kernel's, bit for bit; the others
    are unaffected by them."""
    rng = np.random.default_rng(8)
    J = table4.jacobians(_configurations(table4, 3000, 9))
    J[5, 0] = 0.3 * J[5, 1] - 0.7 * J[5, 2]  # rank m - 1
    J[6, 1] = 0.0  # a zero row
    J[7, 2, 3] = np.nan
    J[8, 0] *= 1e160  # a row the reflections would overflow
    J[9] *= 1e-150
    J[10, 0] = J[10, 1] * (1 + 1e-10)  # the rank test's band or singular
    J[11] = rng.normal(size=J[11].shape) * 1e12  # large but plain: decided compiled
    want = batch_kernel.worst_case_jacobians(J, 2)
    got = compiled.worst_case_stack(J, 2)
    _assert_same_contract(got, want)
    planted = np.arange(5, 11)
    for key in ("worst", "worst_subset", "rho1", "sigma_min", "manipulability", "singular"):
        np.testing.assert_array_equal(getattr(got, key)[planted], getattr(want, key)[planted])
    assert got.singular[[5, 6, 7]].all()
    keep = np.setdiff1d(np.arange(3000), planted)  # the others do not depend on them
    alone = compiled.worst_case_stack(J[keep], 2)
    for key in ("worst", "rho1", "sigma_min", "manipulability"):
        np.testing.assert_array_equal(getattr(got, key)[keep], getattr(alone, key))


@pytest.mark.slow
def test_compiled_without_sigma_and_in_one_thread_is_the_same(panda):
    """singular_values=False gives NaN sigma_min and the same other fields; running in the
    calling thread only (threads=False) gives the same bits as numba's threads."""
    qs = _configurations(panda, 5000, 4)
    with compiled.use_kernel("numba"):
        full = ft.worst_case(panda, qs)
        lean = ft.worst_case(panda, qs, singular_values=False)
    assert np.isnan(lean.sigma_min).all()
    for key in ("worst", "worst_subset", "rho1", "manipulability", "singular"):
        np.testing.assert_array_equal(getattr(lean, key), getattr(full, key))
    J = panda.jacobians(qs)
    a = compiled.worst_case_stack(J, 1)
    b = compiled.worst_case_stack(J, 1, threads=False)
    for key in ("worst", "rho1", "sigma_min", "manipulability"):
        np.testing.assert_array_equal(getattr(a, key), getattr(b, key))


def test_kernel_switch(monkeypatch):
    """auto: numba from COMPILED_MIN_BATCH configurations on, never for K > 3 or m > 6;
    the environment names the kernel; a bad name is one InputError."""
    monkeypatch.delenv(compiled.ENV, raising=False)
    assert compiled.kernel_setting() == "auto"
    big = compiled.COMPILED_MIN_BATCH
    assert compiled.compiled_for(big, 1, 6) and not compiled.compiled_for(big - 1, 1, 6)
    assert not compiled.compiled_for(big, compiled.COMPILED_MAX_LEVEL + 1, 6)
    assert not compiled.compiled_for(big, 1, compiled.COMPILED_MAX_ROWS + 1)
    monkeypatch.setenv(compiled.ENV, "numpy")
    assert not compiled.compiled_for(10**9, 1, 6)
    monkeypatch.setenv(compiled.ENV, "numba")
    assert compiled.compiled_for(1, 1, 6)
    assert not compiled.compiled_for(1, 1, 6, exclude=(2,))  # no way to leave joints out
    with compiled.use_kernel("numpy"):
        assert not compiled.compiled_for(10**9, 1, 6)
    assert compiled.kernel_setting() == "numba"
    monkeypatch.setenv(compiled.ENV, "fortran")
    with pytest.raises(InputError, match="not a kernel; valid: auto, numba, numpy"):
        compiled.kernel_setting()
    with pytest.raises(InputError, match="unknown kernel 'cuda'"):
        compiled.set_kernel("cuda")


def test_cache_fingerprint_covers_every_kernel_source():
    """numba's cache stamp of the kernel covers all its modules and constants, so an edit
    of a callee or of MINOR_EPS cannot leave stale machine code in use."""
    from pathlib import Path

    from fault_tolerance.batch import numba_cache

    here = Path(numba_cache.__file__).parent
    assert {p.name for p in here.glob("numba_*.py")} >= {
        "numba_cache.py", "numba_chain.py", "numba_fused.py", "numba_kernel.py",
        "numba_sigma.py"}
    assert numba_cache._ours(str(here / "numba_sigma.py"))
    assert not numba_cache._ours(str(here / "kernel.py"))
    assert len(numba_cache.fingerprint()) == 64


@pytest.mark.slow
def test_one_compilation_serves_every_caller(panda, table4):
    """Every call (stacks and chains, K = 1..3, read-only inputs, with and without tips)
    runs the one machine code compiled at load: no caller triggers a second compilation."""
    J = table4.jacobians(_configurations(table4, 200, 1))
    J.flags.writeable = False
    for K in (1, 2, 3):
        compiled.worst_case_stack(J, K)
    with compiled.use_kernel("numba"):
        for K in (1, 2):
            ft.worst_case(panda, _configurations(panda, 300, 2), K, tip_positions=K == 1)
        ft.worst_case(table4, _configurations(table4, 300, 2), 3)
    assert len(compiled._modules().fused.signatures) == 1


@pytest.mark.slow
def test_a_slow_first_load_says_compiling(monkeypatch):
    """A load (or compilation) slower than NOTICE_AFTER tells the notice (the CLI prints it
    on stderr); a quick one says nothing."""
    import time

    said: list[str] = []
    monkeypatch.setitem(compiled._STATE, "modules", None)
    monkeypatch.setitem(compiled._STATE, "notice", said.append)
    monkeypatch.setattr(compiled, "NOTICE_AFTER", 0.05)
    monkeypatch.setattr(compiled, "_warm", lambda fused: time.sleep(0.4))
    compiled.prepare()
    # another test process compiling at the same time (a cold cache) adds the lock's notice
    waiting = "another process is compiling the numba kernel; waiting for it"
    told = [s for s in said if not s.startswith(waiting)]
    assert len(told) == 1 and told[0].startswith("compiling the numba kernel")
    count = len(said)
    monkeypatch.setitem(compiled._STATE, "modules", None)
    monkeypatch.setattr(compiled, "_warm", lambda fused: None)
    compiled.prepare()
    assert len(said) == count


@pytest.mark.slow
def test_compiled_rank_quantities_and_deletions(panda, table4):
    """rank's per-sample quantities through the compiled kernel and its QR row deletions:
    the numpy ones to rounding (post_smin relative 1e-11), planted singular members by the
    numpy fallback."""
    from fault_tolerance.batch.deletion import deleted_sigma_min
    from fault_tolerance.ranking.measures import sample_quantities

    for mech, K in ((panda, 1), (table4, 2)):
        J = mech.jacobians(_configurations(mech, 3000, 6))
        J[7, 0] = 0.5 * J[7, 1]  # singular: the Gram fallback, from numpy
        want, ws = sample_quantities(J, K)
        got, gs = sample_quantities(J, K, compiled=True)
        np.testing.assert_array_equal(gs, ws)
        np.testing.assert_allclose(got, want, rtol=1e-11, atol=1e-14)
        _, post = compiled.worst_case_and_deletions(J, K)
        np.testing.assert_allclose(post, deleted_sigma_min(J), rtol=1e-11, atol=1e-14)


@settings(max_examples=80, deadline=None)
@given(st.lists(st.floats(-1e9, 1e9, allow_nan=False), min_size=1, max_size=300),
       st.sampled_from([1.0, -1.0]))
def test_compiled_cos_sin_are_the_numpy_chains_bits(values, sign):
    """The lanes' cos and sign * sin (numba_trig) are robot.trig.cos_sin's bit for bit, at
    any finite angle (past REDUCED too), so the compiled chain's Jacobians and tip
    positions are the numpy chain's."""
    from fault_tolerance.batch import numba_trig
    from fault_tolerance.core.trig import cos_sin

    q = np.array(values + [np.pi, -np.pi, 0.0, np.pi / 2, 2.0**26, -(2.0**26) + 1])
    cs = np.empty((2, q.size))
    numba_trig.cos_sin_lanes(q, q.size, sign, cs)
    c, s = cos_sin(q)
    np.testing.assert_array_equal(cs[0].view(np.int64), c.view(np.int64))
    np.testing.assert_array_equal(cs[1].view(np.int64), (s * sign).view(np.int64))


def test_near_ties_of_sigma_min_are_decided_compiled(monkeypatch):
    """Jacobians whose two smallest singular values tie to 1e-10 (so no number of squarings
    certifies lambda_max) get eigvalsh inside the compiled kernel: no member is flagged
    for the numpy kernel, and sigma_min is the SVD's to 1e-12 relative."""
    rng = np.random.default_rng(21)
    B, m, n = 64, 6, 7
    U = np.linalg.qr(rng.normal(size=(B, m, m)))[0]
    V = np.linalg.qr(rng.normal(size=(B, n, m)))[0]
    s = np.sort(rng.uniform(0.5, 5.0, size=(B, m)), axis=1)[:, ::-1].copy()
    s[:, -2] = s[:, -1] * (1.0 + 1e-10)
    J = np.einsum("bij,bj,bkj->bik", U, s, V)
    flagged = []
    finish = compiled._finish

    def spy(outs, *args):
        flagged.append(int(outs[5].sum()))
        return finish(outs, *args)

    monkeypatch.setattr(compiled, "_finish", spy)
    got = compiled.worst_case_stack(J, 1)
    assert flagged == [0]
    want = np.linalg.svd(J, compute_uv=False)[:, -1]
    np.testing.assert_allclose(got.sigma_min, want, rtol=1e-12, atol=0)
    _assert_same_contract(got, batch_kernel.worst_case_jacobians(J, 1))


def test_engine_worst_case_is_the_fused_kernel_at_any_size(table2, monkeypatch):
    """The manifold engine's stations go through the fused kernel even in a batch of 3
    (below COMPILED_MIN_BATCH), with the numpy kernel's rho and w on the same (chain)
    Jacobians bit for bit; with the numpy setting it is ft.worst_case."""
    from fault_tolerance.robot.worst_case import _chunk, engine_worst_case

    q = _configurations(table2, 3, 4)
    calls = []
    chain = compiled.worst_case_chain

    def spy(*args, **kwargs):
        calls.append(args[1].shape[0])
        return chain(*args, **kwargs)

    monkeypatch.setattr(compiled, "worst_case_chain", spy)
    with compiled.use_kernel("auto"):
        got = engine_worst_case(table2, q, max_failures=2)
    assert calls == [3]
    with compiled.use_kernel("numpy"):
        want = ft.worst_case(table2, q, max_failures=2)
        assert engine_worst_case(table2, q, max_failures=2).worst.tobytes() == \
            want.worst.tobytes()
    assert len(calls) == 1  # the numpy setting: not compiled
    want = _chunk(table2, q, "chain", 2, True, False)  # the numpy kernel on the chain
    np.testing.assert_array_equal(got.worst, want.worst)
    np.testing.assert_array_equal(got.manipulability, want.manipulability)
    np.testing.assert_allclose(got.sigma_min, want.sigma_min, rtol=1e-11, atol=0)


def test_ties_name_the_subset_analyze_names_compiled():
    """The compiled kernel's rule for a tie rounding breaks is the numpy kernel's (the
    first within TIE_TOL of the smallest), so both name the subsets ft.analyze names."""
    from tests.batch.test_kernel import _tied_stack

    stack = _tied_stack()
    want = batch_kernel.worst_case_jacobians(stack, 3)
    got = compiled.worst_case_stack(stack, 3)
    np.testing.assert_array_equal(got.worst_subset, want.worst_subset)
    first = [list(ft.analyze(stack[0], 3).level(f).worst_subset) for f in (1, 2, 3)]
    names = [ft.analyze(stack[0], 3).level(f).subsets.tolist().index(first[f - 1])
             for f in (1, 2, 3)]
    assert (got.worst_subset == names).all()


def test_a_second_process_waits_for_the_compilation(monkeypatch):
    """The machine-wide lock around a kernel load: a holder (here another open of the lock
    file, which flock treats as another process) makes the next load wait and say so; it
    proceeds when the holder lets go."""
    import threading
    import time

    from fault_tolerance.batch import compile_lock

    pytest.importorskip("fcntl")
    monkeypatch.setattr(compile_lock, "WAIT_NOTICE_AFTER", 0.05)
    told, order = [], []

    def second():
        with compile_lock.compile_lock(told.append):
            order.append("second")

    with compile_lock.compile_lock():
        waiter = threading.Thread(target=second)
        waiter.start()
        time.sleep(0.5)
        order.append("first released")
    waiter.join(10)
    assert order == ["first released", "second"]
    assert told and "another process is compiling the numba kernel" in told[0]
    assert compile_lock.lock_path().name.startswith("fault-tolerance-numba-")


def test_a_chain_of_near_ties_is_named_as_analyze_names_it_compiled():
    """The compiled f >= 2 loop kept a later subset only if smaller beyond TIE_TOL than the
    smallest so far: on a chain of near-ties it named (0, 1), 1.4e-12 above the worst it
    reported, where ft.analyze names (0, 2)."""
    from tests.batch.test_kernel import chained_ties

    J = chained_ties()
    level = ft.analyze(J, 2).level(2)
    want = level.subsets.tolist().index(list(level.worst_subset))
    got = compiled.worst_case_stack(np.stack([J] * 3), 2)
    assert (got.worst_subset[:, 1] == want).all() and want != 0
    np.testing.assert_array_equal(got.worst, batch_kernel.worst_case_jacobians(
        np.stack([J] * 3), 2).worst)
