"""The analyze and robots commands: output contract, negative values, degrees, plots."""

import json
import subprocess
import sys
from math import sqrt

import numpy as np
import pytest

import fault_tolerance as ft

PANDA_Q = [-0.5, -0.3, 0.2, -1.9, 0.3, 1.5, 0.9]


def test_json_contract_table4(run_cli):
    code, out, err = run_cli("analyze", "table4-8r", "--failures", "2", "--json")
    assert code == 0
    data = json.loads(out)
    for key in ("robot", "joints", "n", "m", "r", "q", "manipulability", "null_space", "failures"):
        assert key in data
    assert data["robot"] == "table4-8r" and (data["n"], data["m"], data["r"]) == (8, 6, 2)
    assert len(data["null_space"]) == 8 and all(len(row) == 2 for row in data["null_space"])
    f1, f2 = data["failures"]
    for lvl in (f1, f2):
        for key in ("f", "worst", "worst_joints", "mean", "bound", "sum_squares",
                    "speed_retained", "indices"):
            assert key in lvl
    assert f1["f"] == 1 and abs(f1["worst"] - 0.5) < 2e-3 and f1["bound"] == 0.5
    assert abs(f2["worst"] - 0.0957) < 1e-3 and abs(f2["bound"] - 1 / sqrt(28)) < 1e-12
    assert len(f2["indices"]) == 28 and f2["indices"][0]["joints"] == ["joint1", "joint2"]
    assert abs(f2["sum_squares"] - 1.0) < 1e-9
    rho = min(i["rho"] for i in f2["indices"])
    assert rho == f2["worst"]


def test_negative_first_value_both_forms(run_cli):
    q = ",".join(str(v) for v in PANDA_Q)
    a = run_cli("analyze", "panda", "--q", q, "--json")
    b = run_cli("analyze", "panda", f"--q={q}", "--json")
    assert a[0] == b[0] == 0
    da, db = json.loads(a[1]), json.loads(b[1])
    assert da["q"] == PANDA_Q and da["failures"] == db["failures"]
    mech = ft.load("panda", geometry=False)
    ref = ft.analyze(mech.jacobian(PANDA_Q), max_failures=1)
    assert da["failures"][0]["worst"] == pytest.approx(ref.level(1).worst, abs=1e-12)


def test_degrees(run_cli):
    deg = ",".join(str(np.rad2deg(v)) for v in PANDA_Q)
    code, out, _ = run_cli("analyze", "panda", "--q", deg, "--degrees", "--json")
    assert code == 0
    np.testing.assert_allclose(json.loads(out)["q"], PANDA_Q, atol=1e-12)


def test_human_output_and_verdicts(run_cli):
    code, out, _ = run_cli("analyze", "table2-7r")
    assert code == 0
    assert "equally fault tolerant to 1 failure" in out and "bound (9) 0.3780" in out
    code, out, _ = run_cli("analyze", "panda")  # the nominal posture has critical joints
    assert code == 0 and "critical joints: panda_joint2" in out
    code, out, _ = run_cli("analyze", "table4-8r", "--failures", "3")
    assert "every ρ = 0 (f > r = 2" in out


@pytest.mark.slow
def test_plot_written(run_cli, tmp_path):
    png = tmp_path / "t4.png"
    code, _, err = run_cli("analyze", "table4-8r", "--plot", str(png))
    assert code == 0 and png.stat().st_size > 10_000 and png.read_bytes()[:4] == b"\x89PNG"
    assert "wrote" in err


def test_json_is_one_object_and_messages_on_stderr(run_cli):
    q = "3.0,-0.3,0.2,-1.9,0.3,1.5,0.9"  # panda_joint1 above its limit 2.8973
    code, out, err = run_cli("analyze", "panda", "--q", q, "--json")
    assert code == 0
    json.loads(out)
    assert out.count("\n") == 1
    assert "warning: outside joint limits: panda_joint1" in err


def test_struts_and_matrix_sources(run_cli, tmp_path):
    code, out, _ = run_cli("analyze", "table1-gsp7", "--json")
    assert code == 0 and json.loads(out)["joints"][0] == "strut1"
    J = ft.load("eq11-jacobian", geometry=False).jacobian()
    path = tmp_path / "jt.csv"
    np.savetxt(path, J.T, delimiter=",")
    code, out, _ = run_cli("analyze", str(path), "--transpose", "--json")
    assert code == 0 and json.loads(out)["n"] == 7
    path2 = tmp_path / "j.csv"
    np.savetxt(path2, J, delimiter=",")
    code, out2, _ = run_cli("analyze", str(path2), "--json")
    assert json.loads(out2)["failures"] == json.loads(out)["failures"]


def test_robots_command(run_cli):
    code, out, _ = run_cli("robots", "--json")
    data = json.loads(out)
    assert {"table2-7r", "table4-8r", "table1-gsp7", "table3-gsp8", "eq11-jacobian",
            "eq26-jacobian"} <= set(data["builtin"])
    assert "Table II" in data["builtin"]["table2-7r"]
    assert {"panda", "xarm7", "baxter", "ur5"} <= set(data["example_robot_data"])
    code, out, _ = run_cli("robots")
    assert code == 0 and "table2-7r" in out and "panda" in out


def test_every_command_has_help_with_example(run_cli):
    from fault_tolerance.cli import COMMANDS

    for name in COMMANDS:
        code, out, _ = run_cli(name, "--help")
        assert code == 0
        assert "examples:" in out and f"fault-tolerance {name}" in out


@pytest.mark.slow
def test_module_entry_point():
    # a subprocess: the point is `python -m fault_tolerance` and its exit status
    res = subprocess.run([sys.executable, "-m", "fault_tolerance", "analyze", "eq11-jacobian",
                          "--json"], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout)["r"] == 1


def test_ties_of_the_worst_case_are_counted(run_cli):
    code, out, err = run_cli("analyze", "planar4r", "--task", "planar-position",
                             "--failures", "2")
    assert code == 0, err
    assert "worst ρ = 0.3536 (joint1, joint2; 4 sets tie)" in out
    code, out, err = run_cli("analyze", "table4-8r", "--failures", "1", "--json")
    level = json.loads(out)["failures"][0]
    assert code == 0 and level["worst_ties"] == 1


def test_the_proven_optimum_where_the_bound_is_unattainable(run_cli):
    """Table IV's optimal two-failure design read as "rho / bound 0.505" (half of what is
    possible), though Theorem 5 proves 0.0957 the best any 8-joint spatial arm can do."""
    optimum = 2 * np.sin(np.pi / 8) / 8  # Theorem 5, r = 2
    code, out, err = run_cli("analyze", "table4-8r", "--failures", "2", "--json")
    assert code == 0, err
    levels = json.loads(out)["failures"]
    assert levels[0]["optimum"] == levels[0]["bound"] == pytest.approx(1 / sqrt(8) * sqrt(2))
    assert levels[1]["optimum"] == pytest.approx(optimum, abs=1e-15)
    assert levels[1]["bound"] == pytest.approx(sqrt(1 / 28))
    code, out, err = run_cli("analyze", "table4-8r", "--failures", "2", "--top", "1")
    assert "proven optimum 0.0957 (the bound is unattainable for n = 8, m = 6)" in out
    assert "ρ / optimum" in out and "0.998" in out
    assert "(bound 0.1890; proven optimum 0.0957, 99.8 % of it)" in out
    # where the bound is the optimum, nothing changes
    code, out, err = run_cli("analyze", "table2-7r")
    assert "optimum" not in out and "ρ / bound" in out


def test_optima_need_the_task_and_every_failed_set():
    J = ft.load("table4-8r").jacobian()
    assert ft.analyze(J, 2).optima == () and ft.analyze(J, 2).to_dict()["failures"][1][
        "optimum"] is None
    mech = ft.load("table4-8r")
    full = ft.analyze_mechanism(mech, max_failures=2)
    assert full.optimum(2) == pytest.approx(2 * np.sin(np.pi / 8) / 8, abs=1e-15)
    # the documented call that adds the robot gets them too
    doc = ft.analyze_failures(J, 2, mech.joint_names).to_document(mech, mech.q0)
    assert doc["failures"][1]["optimum"] == full.optimum(2)
    # over only some failed sets the optimum of all of them says nothing
    assert ft.analyze_mechanism(mech.with_cannot_fail([0]), max_failures=2).optima == ()
