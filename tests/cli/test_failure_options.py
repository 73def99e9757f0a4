"""``analyze --failure-mode`` / ``--failure-probability`` / ``--rho-min``: JSON, text, errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

import fault_tolerance as ft
from fault_tolerance.failures import free_swinging_rho

Q = "0.3,-0.5,0.2,-2.0,0.1,1.8,0.6"
QV = [float(v) for v in Q.split(",")]
P = "0.01,0.01,0.01,0.1,0.01,0.01,0.01"


@pytest.fixture
def panda(load_robot):
    """The Panda without meshes (the inertias and kinematics are the same)."""
    return load_robot("panda")


def test_default_json_names_the_locked_mode(run_cli):
    code, out, _ = run_cli("analyze", "table2-7r", "--json")
    assert code == 0
    data = json.loads(out)
    assert data["failure_mode"] == "locked" and data["probabilities"] is None
    assert "free_swinging" not in data


def test_free_and_both_json(run_cli, load_robot):
    mech = load_robot("panda")
    J, M = mech.jacobian(QV), mech.mass_matrix(QV)
    code, out, err = run_cli("analyze", "panda", "--q", Q, "--failure-mode", "free", "--json")
    assert code == 0, err
    free = json.loads(out)
    assert free["failure_mode"] == "free"
    rho = free_swinging_rho(J, M, 1)
    got = [i["rho"] for i in free["failures"][0]["indices"]]
    np.testing.assert_allclose(got, rho, rtol=1e-12)
    assert free["failures"][0]["worst"] == pytest.approx(rho.min())
    assert free["critical_joints"] == ["panda_joint7"]  # a free wrist roll cannot be driven
    code, out, _ = run_cli("analyze", "panda", "--q", Q, "--failure-mode", "both", "--json")
    both = json.loads(out)
    locked = ft.analyze(J, 1, mech.joint_names)
    assert both["failures"][0]["worst"] == pytest.approx(locked.level(1).worst, abs=1e-15)
    assert both["free_swinging"]["failures"][0]["worst"] == pytest.approx(rho.min())


def test_probabilities_json_and_text(run_cli, tmp_path):
    code, out, err = run_cli("analyze", "table4-8r", "--failures", "2",
                             "--failure-probability", "0.02,0.02,0.02,0.2,0.02,0.02,0.02,0.02",
                             "--json")
    assert code == 0, err
    data = json.loads(out)
    pr = data["probabilities"]
    assert pr["p"][3] == 0.2 and set(pr) == {"p", "locked"}
    lock = pr["locked"]
    assert [lvl["f"] for lvl in lock["levels"]] == [1, 2]
    # every single failure of table4-8r has rho = 0.5, whatever the probabilities
    assert lock["levels"][0]["expected_rho"] == pytest.approx(0.5, abs=1e-3)
    assert lock["levels"][0]["rho_min"] == pytest.approx(0.25)  # half the bound 0.5
    top = max(lock["importance"], key=lambda d: d["importance"])
    assert top["joint"] == "joint4"
    # the same from a file of 'joint,p' lines, with a comment
    path = tmp_path / "p.csv"
    lines = [f"joint{i + 1},{0.2 if i == 3 else 0.02}" for i in range(8)]
    path.write_text("# mission failure probabilities\n" + "\n".join(lines) + "\n")
    code, out2, err = run_cli("analyze", "table4-8r", "--failures", "2",
                              "--failure-probability", str(path), "--json")
    assert code == 0, err
    assert json.loads(out2)["probabilities"] == pr
    code, text, _ = run_cli("analyze", "table4-8r", "--failures", "2",
                            "--failure-probability", str(path), "--rho-min", "0.3")
    assert code == 0
    assert "failure probabilities (locked)" in text and "joint importance (locked)" in text
    assert "P(ρ ≥ ρ_min over the mission)" in text and "0.3000" in text


@pytest.mark.slow
def test_both_text_side_by_side_and_plot(run_cli, tmp_path):
    png = tmp_path / "fm.png"
    code, out, err = run_cli("analyze", "panda", "--q", Q, "--failure-mode", "both",
                             "--failure-probability", P, "--plot", str(png))
    assert code == 0, err
    assert "ρ locked" in out and "ρ free" in out and "free / locked" in out
    assert "failure probabilities (free-swinging)" in out
    assert png.stat().st_size > 10_000


@pytest.mark.parametrize(
    "argv, message",
    [
        (["table2-7r", "--failure-mode", "free"],
         "error: --failure-mode free needs link masses and inertias, and table2-7r is a DH "
         "table without mass columns; add mass, com_x, com_y, com_z and inertia_xx"),
        (["table1-gsp7", "--failure-mode", "both"], "a strut table"),
        (["table2-7r", "--failure-probability", "0.1,0.2"],
         "error: --failure-probability: 2 failure probabilities for 7 joints"),
        (["table2-7r", "--failure-probability", "0.1,0.1,0.1,1.2,0.1,0.1,-0.1"],
         "must be in [0, 1]; got 1.2, -0.1 for joint4, joint7"),
        (["table2-7r", "--failure-probability", "0.1,x"], "neither an existing file nor"),
        (["table2-7r", "--failure-probability", "missing/p.csv"], "neither an existing file"),
        (["table2-7r", "--failure-probability", "0.1,1e-1e"], "--failure-probability"),
        (["table2-7r", "--rho-min", "-1"], "error: --rho-min must be a number in [0, 1]"),
        (["table2-7r", "--failure-mode", "swing"], "invalid choice"),
    ],
)
def test_errors(run_cli, argv, message):
    code, out, err = run_cli("analyze", *argv)
    assert code == 2 and out == ""
    assert err.startswith("error:") and message in err and "Traceback" not in err


def test_probability_file_errors(run_cli, tmp_path):
    bad = tmp_path / "p.txt"
    bad.write_text("joint1,0.1\nnope,0.2\n")
    code, _, err = run_cli("analyze", "table2-7r", "--failure-probability", str(bad))
    assert code == 2 and "unknown joint 'nope'" in err
    plain = tmp_path / "plain.txt"
    plain.write_text("0.1 0.1\n0.1,0.1\n0.1\n0.1\n0.1\n")
    code, out, err = run_cli("analyze", "table2-7r", "--failure-probability", str(plain),
                             "--json")
    assert code == 0, err
    assert json.loads(out)["probabilities"]["p"] == [0.1] * 7


def _probability_commands(tmp_path):
    """Every command with --failure-probability, on the planar 3R (n = 3)."""
    arm = ("planar3r", "--task", "planar-position")
    pts = tmp_path / "pts.csv"
    pts.write_text("x,y\n1.5,0.5\n")
    return {"analyze": ("analyze", *arm, "--json"),
            "map": ("map", *arm, "--samples", "4", "--json", "--no-progress"),
            "search": ("search", "planar4r", "--task", "planar-position", "--objective",
                       "expected", "--starts", "1", "--json", "--quiet"),
            "path": ("path", *arm, "--line", "1.5,0.5", "1.4,0.6", "--stations", "3",
                     "--seeds", "8", "--json", "--no-progress"),
            "ftw": ("ftw", *arm, "--tasks", str(pts), "--json", "--no-progress")}


@pytest.mark.slow  # five commands load the arm
@pytest.mark.parametrize("value, message", [
    ("1.5", "error: --failure-probability: failure probabilities must be in [0, 1]; got 1.5 "
     "for every joint"),
    ("0.1,0.2", "error: --failure-probability: 2 failure probabilities for 3 joints (joint1, "
     "joint2, joint3); give one per joint (or one for every joint)"),
    ("0.1,x", "error: --failure-probability '0.1,x' is neither an existing file nor "
     "comma-separated numbers (one per joint: joint1, joint2, joint3; or one for every "
     "joint)"),
])
def test_every_command_refuses_a_failure_probability_alike(run_cli, tmp_path, value, message):
    """Audit 39 U item 3: ftw parsed the option itself (its own messages; no FILE)."""
    for name, argv in _probability_commands(tmp_path).items():
        if name == "search":  # a 4R: its own count
            continue
        code, out, err = run_cli(*argv, f"--failure-probability={value}")
        assert (code, out, err.strip()) == (2, "", message), name


@pytest.mark.slow
def test_every_command_reads_one_value_a_list_and_a_file_alike(run_cli, tmp_path):
    """One number for every joint (ftw only took it), a FILE (ftw refused it): the same
    probabilities in every command; all zeros refused only where they leave the result
    undefined (path's weighted fraction, map's and search's E[rho | one failure])."""
    commands = _probability_commands(tmp_path)
    listed = tmp_path / "p.txt"
    listed.write_text("0.1\n0.1\n0.2\n")
    for value, p in (("0.1", [0.1] * 3), (str(listed), [0.1, 0.1, 0.2]),
                     ("0,0,0", [0.0] * 3)):
        docs = {}
        for name in ("analyze", "ftw", "map", "path"):
            code, out, err = run_cli(*commands[name], "--failure-probability", value)
            if name == "path" and value == "0,0,0":
                assert code == 2 and "is 0 for every joint, which weighs no event: the " \
                    "probability-weighted tolerated fraction the planner maximizes would " \
                    "be 0/0" in err
                continue
            if name == "map" and value == "0,0,0":  # its series: E[rho | one failure]
                assert code == 2 and "the probability of exactly one failure is 0 for " \
                    "these failure probabilities, so the expected rho given one failure is " \
                    "undefined" in err
                continue
            assert code == 0, (name, err)
            docs[name] = json.loads(out)
        assert docs["analyze"]["probabilities"]["p"] == p
        assert docs["ftw"]["task_completion"]["failure_probabilities"] == p
        if "path" in docs:
            assert docs["path"]["failure_probability"] == p
            assert docs["map"]["probabilities"] == p
    code, _, err = run_cli(*commands["search"], "--failure-probability", "0")
    assert code == 2 and "the probability of exactly one failure is 0" in err
    code, out, err = run_cli(*commands["search"], "--failure-probability", "0.1")
    assert code == 0 and json.loads(out)["probabilities"] == [0.1] * 4, err


def test_help_has_examples(run_cli):
    code, out, _ = run_cli("analyze", "--help")
    assert code == 0 and "--failure-mode {locked,free,both}" in out and "--rho-min" in out
    assert "analyze panda --failure-mode both" in out


@pytest.mark.parametrize("mode", ["free", "both"])
def test_streamed_json_equals_the_dictionary(run_cli, mode, panda):
    """The streamed --json text parses to the FailureReport's document with the indices."""
    import dataclasses

    from fault_tolerance.failures import failure_report
    from fault_tolerance.io.documents import to_json

    code, out, err = run_cli("analyze", "panda", "--q", Q, "--failures", "2",
                             "--failure-mode", mode, "--failure-probability", P, "--json")
    assert code == 0, err
    mech = panda
    q = np.array(QV)
    report = ft.analyze_mechanism(mech, q, max_failures=2)
    fr = failure_report(report, mass_matrix=mech.mass_matrix(q), failure_mode=mode,
                        probabilities=[float(v) for v in P.split(",")])
    # the CLI also names the joints free-critical at every configuration (a free last joint)
    fr = dataclasses.replace(fr, structural_joints=("panda_joint7",))
    expected = json.loads(to_json(fr.to_document(mech, q)))
    # and the structural zero sets of the analyzed levels (issue 25)
    from fault_tolerance.failures.zero_sets import structural_zeros

    expected["structural_zeros"] = json.loads(to_json(structural_zeros(mech, 2).to_dict()))
    assert json.loads(out) == expected


def test_structural_free_critical_joint_is_named(run_cli):
    """A free last joint is critical at every configuration: analyze names it with the reason."""
    code, out, err = run_cli("analyze", "panda", "--failure-mode", "both", "--json")
    assert code == 0, err
    free = json.loads(out)["free_swinging"]
    assert free["critical_joints"] == free["structural_critical_joints"] == ["panda_joint7"]
    code, out, err = run_cli("analyze", "panda", "--failure-mode", "free")
    assert code == 0, err
    assert ("panda_joint7 is free-swinging critical at every configuration: a free last joint "
            "has zero torque") in " ".join(out.split())
    code, out, err = run_cli("analyze", "panda", "--failure-mode", "free", "--task", "position",
                             "--json")
    data = json.loads(out)
    assert data["critical_joints"] == data["structural_critical_joints"] == []


# ------------------------------------------------------------------ --rho-min checked
FLAT_P = ("--failure-probability", "0.1,0.1,0.1,0.1,0.1,0.1,0.1")


@pytest.mark.parametrize("value", ["2", "1.5"])
def test_rho_min_above_one_is_an_error(run_cli, value):
    # Before: accepted; every "P(rho >= rho_min)" was silently 0.
    code, out, err = run_cli("analyze", "table2-7r", *FLAT_P, "--rho-min", value)
    assert code == 2 and out == ""
    assert err.startswith("error: --rho-min must be a number in [0, 1]")


def test_rho_min_without_probabilities_warns(run_cli):
    code, out, err = run_cli("analyze", "table2-7r", "--rho-min", "0.3")
    assert code == 0
    assert "warning: --rho-min only changes the --failure-probability summaries" in err
    code, out, err = run_cli("analyze", "table2-7r", *FLAT_P, "--rho-min", "0.3")
    assert code == 0 and "warning" not in err


@pytest.mark.parametrize("command", [("analyze", "table2-7r"),
                                     ("search", "table2-7r", "--objective", "expected"),
                                     ("map", "table2-7r", "--samples", "8")])
@pytest.mark.parametrize("values, named", [("nan,0.1,0.1,0.1,0.1,0.1,0.1", "got nan for joint1"),
                                           ("0.1,0.1,inf,0.1,0.1,0.1,-2",
                                            "got inf, -2 for joint3, joint7")])
def test_non_finite_probabilities_name_the_range_value_and_joint(run_cli, command, values,
                                                                   named):
    # Before: 'nan' was "neither an existing file nor comma-separated numbers".
    code, out, err = run_cli(*command, "--failure-probability", values)
    assert code == 2 and out == ""
    assert err == ("error: --failure-probability: failure probabilities must be in [0, 1]; "
                   f"{named}\n")


def test_probability_file_with_nan_names_the_joint(run_cli, tmp_path):
    path = tmp_path / "p.csv"
    path.write_text("joint1,0.1\njoint2,nan\n" + "".join(f"joint{i},0.1\n" for i in range(3, 8)))
    code, out, err = run_cli("analyze", "table2-7r", "--failure-probability", str(path))
    assert code == 2 and err.endswith("must be in [0, 1]; got nan for joint2\n")


@pytest.mark.parametrize("robot, kind, fix", [
    ("table2-7r", "a DH table without mass columns",
     "add mass, com_x, com_y, com_z and inertia_xx .. inertia_zz columns to the table, or use "
     "a URDF robot (e.g. panda)"),
    ("table1-gsp7", "a strut table", "use a URDF robot (e.g. panda) or a DH table with mass "
     "columns"),
    ("eq11-jacobian", "a Jacobian matrix", "use a URDF robot (e.g. panda) or a DH table with "
     "mass columns"),
])
def test_missing_inertia_is_one_sentence(run_cli, robot, kind, fix):
    # Before: "needs link inertias: X is a DH table without mass/com/inertia columns, which
    # has no link masses or inertias, so its ... inertia matrix ... is unknown; ...".
    code, out, err = run_cli("analyze", robot, "--failure-mode", "free")
    assert code == 2 and out == ""
    assert err == (f"error: --failure-mode free needs link masses and inertias, and {robot} "
                   f"is {kind}; {fix}\n")
