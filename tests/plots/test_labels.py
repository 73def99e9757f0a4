"""Names in figures: a robot name that is invalid mathtext ('$\\foo{$') does not break --plot,
and non-Latin joint names plot without glyph warnings (issue 27, class 10)."""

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


# ------------------------------------------------------------------ non-Latin names
def test_non_latin_joint_names_plot_without_glyph_warnings(run_cli, tmp_path):
    rows = ["alpha,a,theta,d,name", "1.5708,0,0,0.3,関節1", "-1.5708,0,0,0,関節2",
            "1.5708,0,0,0.4,关节3", "-1.5708,0,0,0,сустав4", "1.5708,0,0,0.3,σ5",
            "-1.5708,0,0,0,ἄρθρον6", "0,0,0,0.1,ข้อต่อ7"]
    path = tmp_path / "names.csv"
    path.write_text("\n".join(rows) + "\n", encoding="utf-8")
    code, out, err = run_cli("analyze", str(path), "--q", "0.1,0.2,0.3,0.4,0.5,0.6,0.7",
                             "--plot", str(tmp_path / "a.png"))
    assert code == 0, err
    assert "Glyph" not in err and "warning" not in err
    assert (tmp_path / "a.png").stat().st_size > 0
