"""``fault-tolerance compare``: the JSON document, the plot and bad input."""

from __future__ import annotations

import json


def test_compare_two_arms_one_table(run_cli, tmp_path):
    png = tmp_path / "cmp.png"
    code, stdout, err = run_cli("compare", "panda", "xarm7", "--samples", "2000", "--cell",
                                "0.4", "--json", "--plot", str(png), "--no-progress")
    assert code == 0, err
    d = json.loads(stdout)
    assert d["schema"] == "fault-tolerance/compare/1"
    assert [r["name"] for r in d["robots"]] == ["panda", "xarm7"]
    for r in d["robots"]:
        assert r["weak_joint"] in r["joints"] and 0 <= r["region_fraction"] <= 1
        assert r["best_post_failure"] > 0 and r["q05"] <= r["median"] <= r["q95"]
    assert d["best"] in ("panda", "xarm7") and d["best"] in d["verdict"]
    assert png.read_bytes()[:4] == b"\x89PNG"


def test_compare_bad_input(run_cli):
    code, stdout, err = run_cli("compare", "panda")
    assert code == 2 and "two or more robots" in err and err.count("error:") == 1
    code, stdout, err = run_cli("compare", "panda", "no-such-robot-xyz", "--samples", "100")
    assert code == 2 and err.count("error:") == 1
