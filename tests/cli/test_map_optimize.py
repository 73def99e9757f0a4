"""``fault-tolerance map --optimize`` (cli/map_optimize.py): the document, the table, bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest

from fault_tolerance.mapping.output import read
from tests.helpers import DATA

PLANAR3R = str(DATA / "planar3r.csv")


def test_cli_optimize_json_and_out(run_cli, tmp_path):
    out = tmp_path / "cells.npz"
    code, stdout, err = run_cli("map", PLANAR3R, "--task", "planar", "--optimize", "--voxel",
                                "0.5", "--refine", "2", "--json", "--out", str(out))
    assert code == 0, err
    d = json.loads(stdout)
    assert d["schema"] == "fault-tolerance/map-optimize/1"
    assert d["method"] == "traced" and [g["cell"] for g in d["grids"]] == [1.0, 0.5]
    cols, meta = read(out)
    assert {"x", "y", "reachable", "best_rho1", "sigma_min", "q_joint1"} <= set(cols)
    assert meta["fraction"] == d["fraction"]
    ok = ~np.isnan(cols["best_rho1"])
    assert np.all(cols["reachable"][ok]) and np.all(cols["sigma_min"][ok] > 0)


@pytest.mark.parametrize("extra, message", [
    (("--orientation", "1,2"), "--orientation takes 1 or 3 finite numbers, got 1,2"),
    (("--orientation", "1"), "orientation takes roll,pitch,yaw with the spatial task"),
    (("--slice", "w=3"), "--slice takes AXIS=VALUE"),
    (("--failures", "2"), "--optimize maps one failure"),
    (("--orientation", "0,0,0", "--tool-axis", "0,0,1"), "not both"),
    (("--tool-axis", "0,0,0"), "nonzero direction"),
    (("--rolls", "0"), "--rolls must be >= 1"),
    # stop 40's audit: --refine and --samples 1e400 hung, --seeds 1e400 and --rolls 1e400
    # (with --tool-axis) ended in tracebacks, --rolls 1e9 in "out of memory; ask for less
    # (fewer failures, starts or joints)", --adapt 1e400 printed its 401 digits
    (("--refine", "1e400"), "--refine takes 1 to 30 grids, got about 10^400 (the coarsest"),
    (("--samples", "1e400"), "--samples = about 10^400 is more than the 10,000,000 supported"),
    (("--seeds", "1e400"), "--seeds = about 10^400 is more than the 1,048,576 supported"),
    (("--tool-axis", "0,0,-1", "--rolls", "1e9"),
     "--rolls = 1,000,000,000 is more than the 360 supported (one roll angle a degree); use "
     "--rolls <= 360"),
    (("--adapt", "1e400"), "--adapt takes 0 to 3 adaptive levels, got about 10^400 (each"),
])
def test_cli_optimize_bad_input(run_cli, extra, message):
    code, stdout, err = run_cli("map", "panda", "--optimize", "--voxel", "0.5", *extra)
    assert code == 2 and stdout == ""
    assert err.count("error:") == 1 and message in err
