"""Strut tables (robot/loaders/struts.py): what a table may hold, and the checks of its rows."""

from __future__ import annotations

import numpy as np
import pytest

import fault_tolerance as ft

LINES = ("0.000,0.000,1.000,-1.065,0.113,0.000", "-0.172,-0.827,-0.536,0.272,-0.520,0.715",
         "0.877,0.418,-0.239,0.302,-0.785,-0.263", "-0.408,-0.004,-0.913,0.530,0.761,-0.240",
         "0.473,-0.802,0.364,0.460,-0.098,-0.814", "0.065,0.983,-0.174,-1.007,0.062,-0.031",
         "-0.836,0.233,0.497,0.507,0.467,0.633")  # table1-gsp7


def table(tmp_path, extra_header="", cells=()):
    """table1-gsp7 with extra columns: ``cells[i]`` is appended to row i."""
    rows = [line + (f",{cells[i]}" if cells else "") for i, line in enumerate(LINES)]
    path = tmp_path / "struts.csv"
    path.write_text("nx,ny,nz,rx,ry,rz" + extra_header + "\n" + "\n".join(rows) + "\n")
    return path


def test_a_zero_length_strut_in_tb_tp_form_is_refused(tmp_path):
    """tb = tp (coincident attachment points) was accepted, unlike the point form."""
    cells = ["-0.5,0.5"] * 7
    cells[2] = "0.25,0.25"
    path = table(tmp_path, ",tb,tp", cells)
    with pytest.raises(ft.InputError) as info:
        ft.load(path)
    assert str(info.value) == (f"{path}:4: strut 3 has zero length: tb = 0.25 and tp = 0.25 "
                               "put its base and platform points at the same place; give tp "
                               "!= tb (the strut length is |tp - tb|)")
    cells[2] = "0.25,0.3"
    mech = ft.load(table(tmp_path, ",tb,tp", cells))
    np.testing.assert_allclose(mech.struts[2, 6:], [0.25, 0.3])


def test_duplicate_strut_names_are_refused(tmp_path):
    """A name column of repeated names was dropped for strut1..strut7 without a word."""
    path = table(tmp_path, ",name", ["a", "b", "s", "d", "s", "f", "g"])
    with pytest.raises(ft.InputError) as info:
        ft.load(path)
    assert str(info.value) == (f"{path}:6: strut names in column 'name' must be distinct: "
                               "'s' is on lines 4 and 6")
    # an empty cell is named strut<i>, and that name counts too
    path = table(tmp_path, ",name", ["strut2", "", "c", "d", "e", "f", "g"])
    with pytest.raises(ft.InputError, match="'strut2' is on lines 2 and 3"):
        ft.load(path)
    mech = ft.load(table(tmp_path, ",name", ["a", "", "c", "d", "e", "f", "g"]))
    assert mech.joint_names == ("a", "strut2", "c", "d", "e", "f", "g")
