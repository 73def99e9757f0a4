"""QA pass: --rho-min is checked against what rho can be, and says when it does nothing."""

from __future__ import annotations

import pytest

P = ("--failure-probability", "0.1,0.1,0.1,0.1,0.1,0.1,0.1")


@pytest.mark.parametrize("value", ["2", "1.5"])
def test_rho_min_above_one_is_an_error(run_cli, value):
    # Before: accepted; every "P(rho >= rho_min)" was silently 0.
    code, out, err = run_cli("analyze", "table2-7r", *P, "--rho-min", value)
    assert code == 2 and out == ""
    assert err.startswith("error: --rho-min must be a number in [0, 1]")


def test_rho_min_without_probabilities_warns(run_cli):
    code, out, err = run_cli("analyze", "table2-7r", "--rho-min", "0.3")
    assert code == 0
    assert "warning: --rho-min only changes the --failure-probability summaries" in err
    code, out, err = run_cli("analyze", "table2-7r", *P, "--rho-min", "0.3")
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
