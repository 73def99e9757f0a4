"""QA round 2, class 5: no wrong answer without a word (issue 27).

Voxel keys were clipped into the boundary voxels (``--voxel 1e-7``, DH lengths of 1e5:
samples merged into the faces of the map), and a rank-deficient design was ranked
although no arm realizes it ("keeps the design's rho to 7.5e-01").
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import fault_tolerance as ft
from fault_tolerance.errors import InputError
from fault_tolerance.mapping.voxels import voxel_centers, voxel_keys

SPAN = 1 << 20  # voxels each way from the origin per axis


def test_voxel_keys_round_trip_up_to_the_edge_and_refuse_past_it():
    size = 0.5
    inside = np.array([[(SPAN - 1) * size, -SPAN * size, 0.2], [0.1, 0.2, -0.3]])
    centers = voxel_centers(voxel_keys(inside, size), size, 3)
    assert np.all(np.abs(centers - inside) <= size / 2 + 1e-9 * SPAN)
    for outside in ([SPAN * size, 0, 0], [0, -(SPAN + 1) * size, 0], [0, 0, np.inf]):
        with pytest.raises(InputError):
            voxel_keys(np.array([[0.0, 0.0, 0.0], outside]), size)


@pytest.mark.parametrize("voxel", ["1e-300", "1e-7"])
def test_a_voxel_too_small_for_the_workspace_is_refused(run_cli, voxel):
    # Before: 1e-300 gave one voxel for every sample, 1e-7 merged samples at the faces
    code, out, err = run_cli("map", "table2-7r", "--samples", "600", "--chunk-size", "512",
                             "--voxel", voxel, "--no-progress")
    assert code == 2 and out == "" and err.count("\n") == 1
    assert err.startswith(f"error: --voxel = {float(voxel):g} m is too small for this "
                          "workspace")
    suggested = float(err.split("use --voxel >= ")[1].split()[0])
    code, out, err = run_cli("map", "table2-7r", "--samples", "600", "--chunk-size", "512",
                             "--voxel", repr(suggested), "--no-progress", "--json")
    assert code == 0, err
    assert json.loads(out)["workspace"]["cells"] > 1


@pytest.mark.parametrize(("length", "expected"), [
    ("1e5", "is too small for this workspace"),
    ("1e308", "the tip positions are not finite"),
])
def test_huge_link_lengths_are_named(run_cli, tmp_path, length, expected):
    rows = ["alpha,a,theta,d"] + [f"{1.5708 if k % 2 else -1.5708},{length},0,0.2"
                                  for k in range(7)]
    path = tmp_path / "long.csv"
    path.write_text("\n".join(rows) + "\n")
    code, out, err = run_cli("map", str(path), "--samples", "600", "--chunk-size", "512",
                             "--no-progress")
    assert code == 2 and out == "" and err.count("\n") == 1
    assert expected in err


def test_a_rank_deficient_design_is_not_ranked(run_cli, tmp_path):
    # Before: ranked, with "every candidate keeps the design's rho to 6.0e-01"
    rng = np.random.default_rng(1)
    d = rng.normal(size=(7, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    m = np.cross(d, [0.3, 0.0, 0.0])  # seven lines through one point: rank 3
    path = tmp_path / "flat.json"
    path.write_text(json.dumps({"jacobian": np.vstack([d.T, m.T]).tolist(), "m": 6}))
    code, out, err = run_cli("rank", str(path), "--orders", "3", "--samples", "20",
                             "--no-progress")
    assert code == 2 and out == ""
    assert "the Jacobian has rank 3 < 6" in err and "rho is undefined" in err
    with pytest.raises(InputError, match="rank 3 < 6"):
        ft.rank(np.vstack([d.T, m.T]), orders=2, samples=20)
