"""Model checks (robot/loaders/checks.py): models Pinocchio would take wrongly are refused
(issue 27, classes 5 and 9).

A URDF with a kinematic loop gave a corrupt model (joint names 'j1, j3, j3') or a
segmentation fault inside Pinocchio; inertial values its parser cannot read (nan, inf,
text) became 0 and non-physical inertias were analyzed as free-swinging without a word.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import fault_tolerance as ft
from fault_tolerance.errors import ModelError
from tests.helpers import expect_error


def urdf(n: int = 7, inertia=None, extra_joints: str = "") -> str:
    """An n-joint spatial chain; ``inertia[k]`` replaces link k's <inertial> attributes."""
    inertia = inertia or {}
    links = []
    for k in range(n + 1):
        a = {"mass": "1", "ixx": "0.01", "iyy": "0.01", "izz": "0.01", **inertia.get(k, {})}
        links.append(
            f"<link name='l{k}'><inertial><origin xyz='0.05 0 0'/><mass value='{a['mass']}'/>"
            f"<inertia ixx='{a['ixx']}' iyy='{a['iyy']}' izz='{a['izz']}' ixy='0' ixz='0' "
            "iyz='0'/></inertial></link>")
    axes = ("0 0 1", "0 1 0")
    joints = "".join(
        f"<joint name='j{k}' type='revolute'><parent link='l{k - 1}'/><child link='l{k}'/>"
        f"<origin xyz='0 0 0.3'/><axis xyz='{axes[k % 2]}'/>"
        "<limit lower='-2' upper='2' effort='1' velocity='1'/></joint>" for k in range(1, n + 1))
    return f"<robot name='arm'>{''.join(links)}{joints}{extra_joints}</robot>"


Q = "0.1,0.2,0.3,0.4,0.5,0.6,0.7"


@pytest.mark.parametrize(("extra", "expected"), [
    # a link with two parents: the loop closes on l5
    ("<joint name='loop' type='revolute'><parent link='l2'/><child link='l5'/>"
     "<axis xyz='0 0 1'/><limit lower='-1' upper='1' effort='1' velocity='1'/></joint>",
     "link 'l5' is the child of two joints ('j5' and 'loop'): a kinematic loop"),
    ("<joint name='j3' type='fixed'><parent link='l1'/><child link='x'/></joint>",
     "two joints are named 'j3'"),
    ("<joint name='dangling' type='fixed'><parent link='l1'/><child link='nowhere'/></joint>",
     "joint 'dangling' has child link 'nowhere', which is not a declared <link>"),
])
def test_a_urdf_that_is_not_one_tree_is_refused_before_pinocchio(run_cli, tmp_path, extra,
                                                                  expected):
    path = tmp_path / "arm.urdf"
    path.write_text(urdf(extra_joints=extra))
    assert expected in expect_error(run_cli, "analyze", str(path))


def test_two_roots_and_unreachable_links_are_named(tmp_path):
    from xml.etree import ElementTree as ET

    from fault_tolerance.robot.loaders.checks import check_tree

    two = ET.fromstring("<robot><link name='a'/><link name='b'/></robot>")
    with pytest.raises(ModelError, match="one root link .* this one has 2: 'a', 'b'"):
        check_tree(two, "x")
    cycle = ET.fromstring(
        "<robot><link name='r'/><link name='a'/><link name='b'/>"
        "<joint name='ab' type='fixed'><parent link='a'/><child link='b'/></joint>"
        "<joint name='ba' type='fixed'><parent link='b'/><child link='a'/></joint></robot>")
    with pytest.raises(ModelError, match="'a', 'b' are not reachable from the root 'r'"):
        check_tree(cycle, "x")


@pytest.mark.parametrize(("attrs", "expected"), [
    ({"mass": "nan"}, "mass='nan' is not a finite number (Pinocchio reads it as 0)"),
    ({"izz": "inf"}, "izz='inf' is not a finite number"),
    ({"ixx": "heavy"}, "ixx='heavy' is not a finite number"),
    ({"mass": "-1"}, "negative mass -1"),
    ({"ixx": "-0.01"}, "the inertia tensor is not positive semi-definite"),
    ({"izz": "0.05"}, "the principal moments 0.01, 0.01, 0.05 break the triangle inequality"),
])
def test_unreadable_or_unphysical_inertias_are_refused_for_free_swinging(run_cli, tmp_path,
                                                                         attrs, expected):
    path = tmp_path / "arm.urdf"
    path.write_text(urdf(inertia={4: attrs}))
    line = expect_error(run_cli, "analyze", str(path), "--q", Q, "--failure-mode", "free")
    assert f"link 'l4': {expected}" in line
    # the locked-joint analysis needs no inertia: it is not refused
    code, out, err = run_cli("analyze", str(path), "--q", Q, "--json")
    assert code == 0, err
    assert json.loads(out)["failures"][0]["worst"] > 0


def test_the_root_link_and_valid_inertias_pass(tmp_path, load_robot):
    path = tmp_path / "arm.urdf"
    path.write_text(urdf(inertia={0: {"mass": "nan"}}))  # the fixed base never moves
    mech = ft.load(str(path), geometry=False)
    assert mech.inertia_problems == ()
    M = mech.mass_matrix(np.full(7, 0.3))
    assert np.all(np.linalg.eigvalsh(M) > 0)
    assert load_robot("panda").inertia_problems == ()  # example-robot-data's URDFs


def test_the_urdf_model_data_is_built_once(tmp_path, monkeypatch):
    # Before: the axis check built a second Pinocchio data (O(n^3) memory: 4 GB at 400
    # joints) besides the mechanism's own.
    import pinocchio

    path = tmp_path / "arm.urdf"
    path.write_text(urdf())
    built = []
    original = pinocchio.Model.createData

    def counting(model):
        built.append(model.njoints)
        return original(model)

    monkeypatch.setattr(pinocchio.Model, "createData", counting)
    mech = ft.load(str(path), geometry=False)
    assert built == [mech.model.njoints]  # the mechanism's own (before: two at load)


@pytest.mark.parametrize(("content", "expected"), [
    (b"", "is empty; a URDF is XML text in UTF-8 with a <robot> root element"),
    (b"  \n\n", "is empty; a URDF is XML text in UTF-8 with a <robot> root element"),
    (bytes([0x7f, 0x45, 0x4c, 0x46, 0x02, 0x01, 0xb1, 0x00]),
     "is not a UTF-8 XML text file (byte 6 is 0xb1: binary data or another encoding); a URDF "
     "is XML text in UTF-8 with a <robot> root element"),
    # Latin-1 loaded in Pinocchio, then its names raised a UnicodeDecodeError (a traceback)
    ('<?xml version="1.0" encoding="ISO-8859-1"?><robot name="café"><link name="a"/></robot>'
     .encode("latin-1"), "is not a UTF-8 XML text file (byte 59 is 0xe9: binary data or another "
     "encoding); a URDF is XML text in UTF-8 with a <robot> root element"),
    (b"<html><body/></html>", "is not a valid URDF model: its root element is <html>; a URDF "
     "is XML text in UTF-8 with a <robot> root element"),
])
def test_a_file_that_is_no_urdf_text_says_what_it_is(tmp_path, content, expected):
    """urdfdom's internal text (XML_ERROR_EMPTY_DOCUMENT ... model.cpp) was the message."""
    path = tmp_path / "arm.urdf"
    path.write_bytes(content)
    with pytest.raises(ModelError) as info:
        ft.load(path)
    assert str(info.value) == f"{str(path)!r} {expected}"


def test_malformed_xml_names_the_line_not_the_parser_source(tmp_path):
    path = tmp_path / "cut.urdf"
    path.write_text(urdf().replace("</robot>", ""))  # the last line, unclosed
    with pytest.raises(ModelError) as info:
        ft.load(path)
    assert str(info.value) == (f"{str(path)!r} is not a valid URDF model (a URDF is XML text in "
                               "UTF-8 with a <robot> root element): malformed XML "
                               "(XML_ERROR_PARSING) at line 1")


@pytest.mark.slow
def test_length_scale_has_one_check_on_every_path():
    """Audit 39 U item 11: the constructor let numpy's TypeError out for "2" and took
    np.True_; with_length_scale took "2" and refused np.True_; RobotSpec refused "2"."""
    import dataclasses

    from fault_tolerance.robot.spec import RobotSpec

    m = ft.load("planar4r", task="planar-position")
    makers = [m.with_length_scale, lambda L: dataclasses.replace(m, length_scale=L),
              lambda L: RobotSpec(source="planar4r", length_scale=L),
              lambda L: RobotSpec.of("planar4r", length_scale=L)]
    for make in makers:
        got = make("2").length_scale
        assert got == 2.0 and type(got) is float
        for bad in (np.True_, True, "x", [1.0, 2.0], 0, -1.0, np.inf, np.nan):
            with pytest.raises(ft.InputError, match=r"^length_scale must be a finite number "
                               r"of metres > 0, got ") as e:
                make(bad)
            assert e.value.parameter == "length_scale"
