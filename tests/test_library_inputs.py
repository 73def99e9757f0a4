"""Library inputs an audit found mishandled: JSON-clean documents, complex or misshapen
configurations, search and tradeoff sources and keywords, rank's orders and blocks, and a
single string where a list is expected."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

import fault_tolerance as ft
from fault_tolerance.core.schema import document, json_clean
from fault_tolerance.errors import ConfigurationError, InputError
from fault_tolerance.io.documents import to_json
from fault_tolerance.ranking.settings import RankSettings
from fault_tolerance.robot.spec import RobotSpec

IIWA = Path(__file__).parent / "data" / "iiwa14.urdf"


# ------------------------------------------------------------ JSON-clean documents (3)
def test_json_clean_gives_plain_json_values():
    raw = {"nan": np.float64(np.nan), "inf": [math.inf, -np.inf], "i": np.int64(3),
           "b": np.bool_(True), "a": np.array([1.5, np.nan]), "t": (np.float32(0.5), 2),
           "x": 1.25, "s": "text", "none": None}
    clean = json_clean(raw)
    assert clean == {"nan": None, "inf": [None, None], "i": 3, "b": True, "a": [1.5, None],
                     "t": [0.5, 2], "x": 1.25, "s": "text", "none": None}
    assert type(clean["i"]) is int and type(clean["b"]) is bool
    assert type(clean["a"][0]) is float and type(clean["t"][0]) is float
    assert math.isnan(raw["nan"])  # the input is not changed


def test_the_writer_and_the_documents_clean_the_same_way():
    body = {"v": [np.nan, np.int64(4), np.inf], "w": np.float64(2.0)}
    doc = document("theory", body)
    assert doc == {"schema": "fault-tolerance/theory/1", "version": ft.__version__,
                   "v": [None, 4, None], "w": 2.0}
    assert json.loads(to_json(body)) == {"v": [None, 4, None], "w": 2.0}
    assert json.loads(json.dumps(doc, allow_nan=False)) == doc


def test_structural_zeros_without_a_zero_set_have_a_null_certificate():
    zeros = ft.structural_zeros(ft.load("table2-7r"), 1)
    assert math.isnan(zeros.certificate)  # the attribute keeps NaN: no zero set to measure
    d = zeros.to_dict()
    assert d["certificate"] is None and d["samples"] == 24
    assert d["levels"] == [{"f": 1, "zero_sets": 0, "total": 7, "every_set": False,
                            "minimal": []}]
    json.dumps(d, allow_nan=False)


def test_theory_of_a_numpy_integer_is_json_clean():
    doc = ft.theory(np.int64(7)).to_document()
    text = json.dumps(doc, allow_nan=False)
    assert json.loads(text)["n"] == 7 and type(doc["n"]) is int and doc["r"] == 1
    assert doc["failures"][0]["worst"] == pytest.approx(1 / math.sqrt(7))


@pytest.mark.slow
def test_design_of_numpy_integers_is_json_clean():
    doc = ft.design_robot(np.int64(7)).to_document()
    assert type(doc["seed"]) is int and doc["n"] == 7 and type(doc["n"]) is int
    json.dumps(doc, allow_nan=False)


@pytest.mark.slow
def test_self_motion_document_writes_unlimited_joints_as_null():
    mech = ft.load("planar3r", task="planar-position")
    doc = ft.self_motion(mech, [1.0, 0.5]).to_document()
    assert doc["limits"]["lower"] == [None, None, None]
    assert doc["limits"]["upper"] == [None, None, None]
    json.dumps(doc, allow_nan=False)


# ------------------------------------------------------- configurations of a mechanism (8)
@pytest.fixture(scope="module")
def arm():
    return ft.load("table2-7r")


@pytest.mark.parametrize("call", [
    lambda m, q: m.check_q(q),
    lambda m, q: m.jacobian(q),
    lambda m, q: m.worst_rho(q),
    lambda m, q: m.check_qs(np.vstack([q, q])),
    lambda m, q: ft.worst_case(m, q),
    lambda m, q: ft.analyze_mechanism(m, q),
])
def test_complex_configurations_are_refused(arm, call):
    with pytest.raises(ConfigurationError, match="got complex values"):
        call(arm, np.full(7, 0.3 + 1j))


def test_a_complex_list_is_refused_and_a_real_complex_dtype_too(arm):
    with pytest.raises(ConfigurationError, match="7 real numbers; got complex values"):
        arm.check_q([0.3j] * 7)
    with pytest.raises(ConfigurationError, match="got complex values"):
        arm.check_q(np.zeros(7, dtype=complex))  # no imaginary part, still not a real array


@pytest.mark.parametrize("q, shape", [([1.0, 2.0], "(2,)"), (1.0, "()"),
                                      (np.zeros((2, 3)), "(2, 3)")])
def test_canonical_names_the_expected_shape(arm, q, shape):
    with pytest.raises(ConfigurationError, match=rf"shape \(\.\.\., 7\) .* got shape "
                                                 rf"{shape.replace('(', '.').replace(')', '.')}"):
        arm.canonical(q)


def test_canonical_still_maps_angles_to_their_least_equivalent(arm):
    out = arm.canonical(np.full((2, 7), 2 * np.pi + 0.25))
    assert out.shape == (2, 7)
    np.testing.assert_allclose(out, 0.25, atol=1e-12)  # table2-7r: unlimited revolutes


@pytest.mark.parametrize("tol", [np.nan, -1e-3, np.inf, "0.1", True])
def test_outside_limits_checks_its_tolerance(tol):
    mech = ft.load("panda", geometry=False)
    with pytest.raises(InputError, match="tol must be a finite number >= 0"):
        mech.outside_limits(mech.q0, tol=tol)


def test_outside_limits_with_a_valid_tolerance():
    mech = ft.load("panda", geometry=False)
    assert mech.outside_limits(mech.q0, tol=0) == ()
    q = mech.q0.copy()
    q[3] = mech.upper[3] + 0.01
    assert mech.outside_limits(q, tol=0.0) == ("panda_joint4",)
    assert mech.outside_limits(q, tol=0.02) == ()


# --------------------------------------------------------------- search and tradeoff (4, 5)
@pytest.mark.parametrize("source, kind", [(5, "int"), (None, "NoneType"),
                                          (np.ones((3, 5)), "ndarray"), ([1, 2], "list")])
@pytest.mark.parametrize("function", [ft.search, ft.tradeoff])
def test_search_sources_that_are_not_robots_are_refused(function, source, kind):
    with pytest.raises(InputError, match=rf"mech must be a Mechanism \(ft.load\(...\)\) or a "
                                         rf"robot name or file \(a str or path\), got {kind}"):
        function(source)


def test_tradeoff_refuses_its_own_floor_and_unknown_keywords():
    mech = ft.load("planar3r", task="planar-position")
    with pytest.raises(InputError, match="tradeoff sets min_manipulability itself") as e:
        ft.tradeoff(mech, fractions=(0,), min_manipulability=0.1)
    assert e.value.parameter == "min_manipulability"
    with pytest.raises(InputError, match="unknown keyword argument 'bogus'; it takes "
                                         "fractions and the options of ft.search: "
                                         "max_failures, starts, seed"):
        ft.tradeoff(mech, bogus=1)
    with pytest.raises(InputError, match="did you mean 'screen'"):
        ft.tradeoff(mech, scren=10)


@pytest.mark.parametrize("fractions, message", [
    ("a", "expected fractions: numbers in"), (5, r"must be in \[0, 1\), got \[5.0\]"),
    ((), r"must be in \[0, 1\), got \[\]")])
def test_tradeoff_fractions_are_checked(fractions, message):
    with pytest.raises(InputError, match=message):
        ft.tradeoff(ft.load("planar3r", task="planar-position"), fractions=fractions)


@pytest.mark.slow
def test_tradeoff_takes_a_robot_name_as_search_does():
    curve = ft.tradeoff("table2-7r", fractions=(0,), starts=3, screen=200, robust_radius=0)
    assert curve.robot == "table2-7r" and curve.worst.shape == (1, 1)
    # within the search's lexicographic tolerance of the optimum, bound (9) = 1/sqrt(7)
    assert 1 / math.sqrt(7) - 1e-3 < curve.worst[0, 0] <= 1 / math.sqrt(7) + 1e-12


# -------------------------------------------------------------------------- rank (6)
@pytest.mark.parametrize("kw, parameter, message", [
    (dict(orders=np.zeros((0, 7), int)), "orders",
     r"with C >= 1, got an array of shape \(0, 7\)"),
    (dict(orders=np.array([[0.5, 1, 2, 3, 4, 5, 6]])), "orders",
     r"whole column indices 0..6, got \[0.5, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0\] \(row 0\)"),
    (dict(orders=[[0, 1, 2, 3, 4, 5, 6], [0, 1, 2, 3, 4, 5, 5]]), "orders",
     r"a permutation of 0..6, got \[0, 1, 2, 3, 4, 5, 5\] \(row 1\)"),
    (dict(orders=np.arange(7)), "orders", r"got an array of shape \(7,\)"),
    (dict(orders=None), "orders", "the number of orders must be a whole number >= 1"),
    (dict(candidate_block=0), "candidate_block", "candidate_block must be a whole number >= 1"),
    (dict(candidate_block=1.5), "candidate_block", "whole number >= 1 .*got 1.5"),
    (dict(sample_block=0), "sample_block", "sample_block must be a whole number >= 1"),
    (dict(sample_block=-1), "sample_block", "whole number >= 1 .*got -1"),
    (dict(pareto="pre_w_mean"), "pareto",
     "pareto needs two measures, got the one measure 'pre_w_mean'"),
    (dict(pareto=None), "pareto", "pareto must be two measures"),
])
def test_rank_arguments_are_refused_with_their_name(kw, parameter, message):
    with pytest.raises(InputError, match=message) as e:
        ft.rank("eq11-jacobian", **{"orders": 6, "samples": 50, **kw})
    assert e.value.parameter == parameter


def test_rank_pareto_as_one_comma_separated_string():
    settings = RankSettings(pareto="pre_w_mean, post_smin_mean")
    assert settings.pareto == ("pre_w_mean", "post_smin_mean")
    assert RankSettings(pareto=["pre_w_mean", "post_w_mean"]).pareto == ("pre_w_mean",
                                                                         "post_w_mean")


# ------------------------------------------------------------- one string for a list (7)
def test_one_joint_name_is_one_joint_and_commas_separate_joints():
    assert ft.load(IIWA, joints="iiwa_joint_1", geometry=False).joint_names == ("iiwa_joint_1",)
    assert ft.load(IIWA, joints="iiwa_joint_2, iiwa_joint_1", geometry=False).joint_names == (
        "iiwa_joint_2", "iiwa_joint_1")
    with pytest.raises(ft.JointNotFound, match="unknown joint 'bogus'"):
        ft.load(IIWA, joints="bogus", geometry=False)
    with pytest.raises(InputError, match="joints must be a list of names"):
        ft.load(IIWA, joints=5, geometry=False)


@pytest.mark.slow
def test_one_package_directory_is_one_directory(tmp_path):
    assert ft.load(IIWA, package_dirs=str(tmp_path), geometry=False).n == 7
    assert ft.load(IIWA, package_dirs=tmp_path, geometry=False).n == 7
    with pytest.raises(InputError, match=f"package directory '{tmp_path / 'no'}' does not"):
        ft.load(IIWA, package_dirs=str(tmp_path / "no"), geometry=False)


def test_robot_spec_takes_one_string_as_load_does(tmp_path):
    spec = RobotSpec.of("table2-7r", joints="a,b", package_dirs=str(tmp_path))
    assert spec.joints == ("a", "b") and spec.package_dirs == (str(tmp_path),)
    assert RobotSpec.of("table2-7r", joints=["a"]).joints == ("a",)
    assert RobotSpec.of("table2-7r").joints is None


def test_compare_of_one_string_is_one_robot():
    with pytest.raises(InputError, match="two or more robots .*got 1: 'table2-7r'"):
        ft.compare("table2-7r")


@pytest.mark.parametrize("source, message", [
    ("", "a robot source is empty"), ("   ", "a robot source is empty"),
    (None, r"a robot name or a file \(a str or path\), got NoneType"),
    (5, "got int")])
def test_load_refuses_empty_and_non_text_sources(source, message):
    with pytest.raises(InputError, match=message) as e:
        ft.load(source)
    assert e.value.parameter == "source"
