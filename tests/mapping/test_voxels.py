"""The map's voxel keys (mapping/voxels.py): no wrong answer without a word (issue 27, class 5).

Voxel keys were clipped into the boundary voxels (``--voxel 1e-7``, DH lengths of 1e5:
samples merged into the faces of the map).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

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
