"""Environment and usage errors: a missing dependency, arguments a command does not take."""

from __future__ import annotations

import sys


def hide(monkeypatch, module: str) -> None:
    """Make ``import module`` fail as for an absent package, for this test only."""
    # Pinocchio may already be imported by other tests: drop it (and what holds it) from
    # sys.modules for this test only, and make a new import fail as an absent package does.
    for name in list(sys.modules):
        if name == module or name.startswith(module + "."):
            monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, module, None)  # import -> ModuleNotFoundError


def test_missing_pinocchio_names_the_package_to_install(run_cli, monkeypatch):
    hide(monkeypatch, "pinocchio")
    code, out, err = run_cli("analyze", "table2-7r")  # a DH table is built into a pin.Model
    assert code == 2 and out == ""
    assert err.startswith("error: this command needs the Python package 'pinocchio'")
    assert "pip install 'pin'" in err and err.count("\n") == 1 and "Traceback" not in err


def test_missing_robot_data_loaders_is_named_for_an_example_robot(run_cli, monkeypatch):
    hide(monkeypatch, "example_robot_data")
    code, out, err = run_cli("analyze", "panda")
    assert code == 2 and out == "" and err.count("\n") == 1
    assert "pip install example-robot-data-loaders" in err and "table2-7r" in err


def test_an_unknown_module_is_not_blamed_on_the_environment():
    from fault_tolerance.cli import missing_package_message

    assert missing_package_message(ModuleNotFoundError("x", name="nope")).startswith(
        "internal error")


def test_unrecognized_arguments_name_the_command_help(run_cli):
    code, out, err = run_cli("design", "8", "--failures", "2")
    assert code == 2 and out == "" and err.count("\n") == 1
    assert "unrecognized arguments: 8; the number of joints is an option: --n 8" in err
    assert "(see 'fault-tolerance design --help')" in err
    code, _, err = run_cli("analyze", "table2-7r", "--bogus", "3")
    assert code == 2 and "arguments: --bogus 3 (see 'fault-tolerance analyze --help')" in err
