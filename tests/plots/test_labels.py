"""QA pass: a robot name that is invalid mathtext ('$\\foo{$') does not break --plot."""

from __future__ import annotations

from pathlib import Path

import pytest

import fault_tolerance

NAME = "# name: $\\undefinedcmd{$"


@pytest.fixture
def math_name_table(tmp_path):
    data = Path(fault_tolerance.__file__).parent / "robot" / "data" / "table2-7r.csv"
    body = [line for line in data.read_text().splitlines() if not line.startswith("# name")]
    path = tmp_path / "math.csv"
    path.write_text("\n".join([NAME, *body]) + "\n")
    return path


@pytest.mark.parametrize("argv", [
    ("map", "--samples", "300", "--voxel", "0.5", "--no-progress"),
    ("rank", "--orders", "2", "--samples", "50", "--no-progress"),
    ("search", "--starts", "2", "--seed", "0"),
])
@pytest.mark.slow
def test_plot_with_a_mathtext_name(run_cli, tmp_path, math_name_table, argv):
    # Before: ParseFatalException traceback from matplotlib's mathtext (map, rank, search).
    png = tmp_path / "p.png"
    code, out, err = run_cli(argv[0], str(math_name_table), *argv[1:], "--plot", str(png))
    assert code == 0, err
    assert "Traceback" not in err and png.stat().st_size > 1000
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_valid_mathtext_is_still_rendered_as_math():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from fault_tolerance.io.files import _literal_bad_math

    fig, ax = plt.subplots()
    good = ax.set_title(r"worst $\rho_1$")
    bad = ax.set_xlabel("$\\undefinedcmd{$")
    _literal_bad_math(fig)
    assert good.get_parse_math() and not bad.get_parse_math()
    plt.close(fig)
