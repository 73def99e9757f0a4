"""The JSON contract: one header, one level serializer, one encoder, the streamed writer; and
no module but core/schema.py writing the header (or the level keys) itself."""

from __future__ import annotations

import io
import json
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import fault_tolerance as ft
import fault_tolerance.io.documents as docs
from fault_tolerance.core.schema import LEVEL_KEYS, document, level_dict, schema_name
from fault_tolerance.failures import analyze_failures, failure_report

PACKAGE = Path(ft.__file__).parent


def test_document_is_headed_by_schema_and_version():
    d = document("map", {"n": 7, "failures": []})
    assert d == {"schema": "fault-tolerance/map/1", "version": ft.__version__, "n": 7,
                 "failures": []}
    assert list(d)[:2] == ["schema", "version"] and schema_name("x") == "fault-tolerance/x/1"
    with pytest.raises(ValueError, match="header keys"):
        document("map", {"schema": "mine"})


def test_level_dict_starts_with_the_level_keys_and_computes_gap():
    lv = level_dict(np.int64(2), np.float64(0.25), ("a", "b"), 0.5, best=0.9)
    assert lv == {"f": 2, "worst": 0.25, "worst_joints": ["a", "b"], "bound": 0.5,
                  "gap": 0.25, "best": 0.9}
    assert tuple(lv)[:5] == LEVEL_KEYS and type(lv["f"]) is int and type(lv["worst"]) is float
    assert level_dict(1, None, None, 0.5)["gap"] is None
    assert level_dict(1, 0.3, ["a"], None)["gap"] is None
    with pytest.raises(ValueError, match="redefine"):
        level_dict(1, 0.3, ["a"], 0.5, gap=0.0)


def test_to_json_converts_numpy_and_writes_non_finite_as_null():
    text = docs.to_json({"a": np.array([1.0, np.nan]), "b": np.float32(0.5), "c": np.int64(3),
                         "d": (np.bool_(True), float("inf")), "e": {"f": -np.inf}})
    assert json.loads(text) == {"a": [1.0, None], "b": 0.5, "c": 3, "d": [True, None],
                                "e": {"f": None}}


def test_mechanism_fields(load_robot):
    mech = load_robot("table2-7r")
    assert docs.mechanism_fields(mech) == {"robot": "table2-7r", "source": mech.source,
                                           "task": "spatial", "tip": mech.tip_frame}
    assert docs.mechanism_fields(None) == {}


@pytest.mark.slow
@settings(max_examples=25, deadline=None)
@given(n=st.integers(7, 9), K=st.integers(1, 4), chunk=st.integers(1, 5),
       mode=st.sampled_from(["locked", "free"]), seed=st.integers(0, 2**16))
def test_streamed_json_parses_to_the_document(n, K, chunk, mode, seed):
    """Random Jacobians and inertias, levels past r (rho = 0), chunks smaller than a level."""
    rng = np.random.default_rng(seed)
    J = rng.standard_normal((6, n))
    A = rng.standard_normal((n, n))
    rep = analyze_failures(J, min(K, n), mass_matrix=A @ A.T + n * np.eye(n), failure_mode=mode)
    old, docs.CHUNK = docs.CHUNK, chunk
    try:
        buf = io.StringIO()
        docs.write_json(rep.to_document(indices=False), buf, rep.json_levels)
    finally:
        docs.CHUNK = old
    text = buf.getvalue()
    assert text.endswith("}\n") and text.count("\n") == 1
    assert json.loads(text) == json.loads(docs.to_json(rep.to_document()))
    assert json.loads(text)["failures"][0]["indices"][0]["joints"] == ["q1"]


def _check_document(command, d):
    assert list(d)[:2] == ["schema", "version"] and d["schema"] == schema_name(command)
    assert d["failures"] and all(tuple(lv)[:5] == LEVEL_KEYS for lv in d["failures"])


def test_core_and_failure_results_give_their_documents(load_robot):
    J = np.random.default_rng(3).standard_normal((6, 8))
    _check_document("analyze", failure_report(ft.analyze(J, 2)).to_document())
    _check_document("theory", ft.theory(8, 6, 2).to_document())
    mech = load_robot("table2-7r")
    analyzed = failure_report(ft.analyze(mech.jacobian(mech.q0), 1)).to_document(mech, mech.q0)
    assert list(analyzed)[2:7] == ["robot", "source", "task", "tip", "q"]
    assert analyzed["q"] == mech.q0.tolist() and analyzed["failure_mode"] == "locked"
    assert analyzed["length_scale"] == 1.0  # stop 37's audit: rho depends on it, unrecorded


@pytest.mark.slow
def test_design_and_map_give_their_documents():
    design = ft.design_robot(7, synthesis_starts=1).to_document(written=["a.csv"])
    _check_document("design", design)
    assert design["written"] == ["a.csv"]
    _check_document("map", ft.map("table2-7r", samples=128, chunk_size=128).to_document())


def _sources():
    for path in sorted(PACKAGE.rglob("*.py")):
        yield path.relative_to(PACKAGE).as_posix(), path.read_text(encoding="utf-8")


def test_only_core_schema_writes_the_header():
    """One header: no other module puts the version into a document or spells the schema."""
    spelled = re.compile(r"[\"']fault-tolerance/")  # a string literal, not a docstring's name
    bad = [name for name, text in _sources()
           if name != "core/schema.py" and spelled.search(text)]
    assert bad == []
    users = {name for name, text in _sources() if re.search(r"(?<![\w.])__version__", text)}
    assert users == {"__init__.py", "_version.py", "core/schema.py"}


def test_only_core_schema_spells_the_gap():
    """One level serializer: no other module writes a level's "gap" key itself."""
    bad = [name for name, text in _sources()
           if name != "core/schema.py" and re.search(r"[\"']gap[\"']\s*:", text)]
    assert bad == []


def test_only_io_tables_imports_pyarrow():
    bad = [name for name, text in _sources()
           if name != "io/tables.py" and re.search(r"^\s*(import|from) pyarrow", text, re.M)]
    assert bad == []
