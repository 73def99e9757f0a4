"""The meshcat viewer without a browser: geometry, colours, static export, loopback server, CLI.

Geometry is checked against an independent numpy product of DH matrices; colours and the
camera by decoding the meshcat commands embedded in the exported page; the server by the
kernel's socket table (/proc/net/tcp*) and a real websocket client.
"""

from __future__ import annotations

import os
import re
import signal
import socket
import subprocess
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest

import fault_tolerance as ft
from fault_tolerance.core.numerics import ZERO_TOL
from fault_tolerance.errors import InputError, JointNotFound, ViewerError
from fault_tolerance.robot.loaders.dh import format_dh_table
from fault_tolerance.viewer import colors, geometry
from fault_tolerance.viewer.export import recording_visualizer
from fault_tolerance.viewer.marks import compute_marks, resolve_joints
from tests.helpers import CLI, ROOT
from tests.oracles import rx, rz, tr
from tests.viewer.pages import object_colors, rgb_int, scene_commands


# ---------------------------------------------------------------- oracles and helpers
def dh_joint_frames(dh, q):
    """Oracle: world frame of each revolute joint (z = axis) and the tip, numpy products."""
    T = dh["base"].copy()
    frames = []
    for i in range(len(dh["alpha"])):
        th = dh["theta"][i] + q[i]
        if dh["convention"] == "standard":
            frames.append(T @ rz(q[i]))
            T = T @ rz(th) @ tr(0, 0, dh["d"][i]) @ tr(dh["a"][i], 0, 0) @ rx(dh["alpha"][i])
        else:
            T = T @ rx(dh["alpha"][i]) @ tr(dh["a"][i], 0, 0)
            frames.append(T @ rz(th))
            T = T @ rz(th) @ tr(0, 0, dh["d"][i])
    return frames, T


def placements(mech, gm, q):
    import pinocchio as pin

    data = mech.model.createData()
    gdata = gm.createData()
    pin.forwardKinematics(mech.model, data, mech.configuration(q))
    pin.updateGeometryPlacements(mech.model, data, gm, gdata)
    return {obj.name: gdata.oMg[k] for k, obj in enumerate(gm.geometryObjects)}


def segment_ends(M, obj):
    """World end points of a z-aligned capsule or cylinder at placement M."""
    half = obj.geometry.halfLength
    z = M.rotation[:, 2]
    return M.translation - half * z, M.translation + half * z


def write_random_dh(tmp_path, seed, convention, scale=1.0, n=7,
                    base=(0.1, -0.2, 0.3, 0.1, 0.2, -0.3)):
    rng = np.random.default_rng(seed)
    alpha = rng.uniform(-np.pi, np.pi, n)
    a = scale * rng.uniform(-1, 1, n)
    theta = rng.uniform(-np.pi, np.pi, n)
    d = scale * rng.uniform(-1, 1, n)
    path = tmp_path / f"arm_{convention}_{seed}_{scale}.csv"
    path.write_text(format_dh_table(alpha, a, theta, d, convention=convention, name="random",
                                    base=None if base is None else list(base)))
    return path


def listening_addresses(port: int) -> list[str]:
    """Local addresses of the LISTEN sockets on ``port`` (from /proc/net/tcp and tcp6)."""
    out = []
    for name, width in (("/proc/net/tcp", 8), ("/proc/net/tcp6", 32)):
        try:
            lines = Path(name).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            fields = line.split()
            addr, port_hex = fields[1].split(":")
            if int(port_hex, 16) == port and fields[3] == "0A":  # 0A = LISTEN
                if width == 8:
                    out.append(socket.inet_ntop(socket.AF_INET, bytes.fromhex(addr)[::-1]))
                else:
                    raw = bytes.fromhex(addr)
                    raw = b"".join(raw[i:i + 4][::-1] for i in range(0, 16, 4))
                    out.append(socket.inet_ntop(socket.AF_INET6, raw))
    return out


def non_loopback_ipv4() -> str | None:
    """An IPv4 address of this machine that is not loopback, if any."""
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.connect(("10.255.255.255", 1))  # no packet is sent for UDP connect
            ip = s.getsockname()[0]
    except OSError:
        return None
    return None if ip.startswith("127.") else ip


# ---------------------------------------------------------------------------- marks
def test_marks_table2_failed_joint_rho_is_one_over_sqrt7(table2):
    mech = table2
    marks = compute_marks(mech, mech.q0, ["joint3"])
    assert marks.failed == ("joint3",)
    assert marks.red == ("joint3",)
    assert abs(marks.failed_rho - 1 / np.sqrt(7)) < 2e-3
    assert marks.critical == ()
    assert marks.role_of("joint3") is colors.FAILED
    assert marks.role_of("joint1") is colors.JOINT


def test_marks_table4_worst_pair_is_the_papers_value(table4):
    mech = table4
    marks = compute_marks(mech, mech.q0, worst=2)
    assert abs(marks.worst_rho - 2 * np.sin(np.pi / 8) / 8) < 2e-3
    # the marked pair really is the worst: no pair of deleted columns is lower
    J = mech.jacobian(mech.q0)
    idx = [mech.joint_names.index(n) for n in marks.worst]
    assert len(idx) == 2
    keep = [k for k in range(8) if k not in idx]
    w = np.sqrt(np.linalg.det(J @ J.T))
    rho_oracle = np.sqrt(np.linalg.det(J[:, keep] @ J[:, keep].T)) / w
    assert abs(rho_oracle - marks.worst_rho) < 1e-9
    assert set(marks.red) == set(marks.worst)


def test_marks_critical_joints_match_rank_loss_of_the_reduced_jacobian(panda):
    mech = panda
    # q2 = 0 aligns the axes of joints 1 and 3: the null space is (e1 - e3) / sqrt(2), so
    # every other joint is critical
    q = np.array([0.0, 0.0, 0.0, -1.5, 0.0, 1.5, 0.8])
    marks = compute_marks(mech, q)
    J = mech.jacobian(q)
    oracle = tuple(
        name for k, name in enumerate(mech.joint_names)
        if np.linalg.svd(np.delete(J, k, axis=1), compute_uv=False)[-1] < 1e-7
    )
    assert marks.critical == oracle
    assert len(marks.critical) == 5 and "panda_joint1" not in marks.critical
    for name in marks.critical:
        assert marks.role_of(name) is colors.CRITICAL
    assert ZERO_TOL < 1e-6


def test_marks_unknown_joint_lists_the_valid_ones(table2):
    mech = table2
    with pytest.raises(JointNotFound) as e:
        compute_marks(mech, mech.q0, ["joint9"])
    assert "joint1" in str(e.value) and "joint7" in str(e.value)
    with pytest.raises(InputError):
        resolve_joints([7], mech.joint_names)
    assert resolve_joints([2, "joint1", "joint1"], mech.joint_names) == ("joint1", "joint3")
    with pytest.raises(InputError, match="worst must be"):
        compute_marks(mech, mech.q0, worst=0)


def test_legend_names_every_colour_in_use(table4):
    mech = table4
    marks = compute_marks(mech, mech.q0, ["joint1"], worst=2)
    text = marks.legend([(colors.TOOL, "tool")])
    assert text.startswith("colour key for table4-8r:")
    assert "red" in text and "failed: joint1" in text and "worst case of 2 failures" in text
    assert "orange" in text and "critical" in text and "green" in text
    assert "ft-legend" in marks.legend_html()


# ------------------------------------------------------------------------- geometry
@pytest.mark.parametrize("convention", ["standard", "modified"])
@pytest.mark.parametrize("seed", [0, 1])
def test_dh_geometry_follows_numpy_dh_frames(tmp_path, convention, seed):
    mech = ft.load(write_random_dh(tmp_path, seed, convention))
    marks = compute_marks(mech, mech.q0, ["joint2"])
    gm, sizes = geometry.chain_geometry(mech, marks)
    q = np.random.default_rng(seed + 10).uniform(-np.pi, np.pi, mech.n)
    frames, tip = dh_joint_frames(mech.dh, q)
    M = placements(mech, gm, q)
    objs = {o.name: o for o in gm.geometryObjects}
    for name, F in zip(mech.joint_names, frames):
        cyl = M[f"joint_{name}"]
        np.testing.assert_allclose(cyl.translation, F[:3, 3], atol=1e-9)
        assert abs(abs(cyl.rotation[:, 2] @ F[:3, 2]) - 1) < 1e-9  # along the joint axis
        colour = objs[f"joint_{name}"].meshColor
        want = colors.FAILED if name == "joint2" else colors.JOINT
        np.testing.assert_allclose(colour, want.array)
    np.testing.assert_allclose(M["tool"].translation, tip[:3, 3], atol=1e-9)
    # each link's segments form a path from one joint origin to the next (or the tip)
    origins = [np.zeros(3)] + [F[:3, 3] for F in frames] + [tip[:3, 3]]
    for k in range(len(origins) - 1):
        segs = sorted(n for n in M if n.startswith(f"link{k}_"))
        ends = [segment_ends(M[s], objs[s]) for s in segs]
        if np.linalg.norm(origins[k + 1] - origins[k]) < 1e-9:
            continue
        pts = [p for e in ends for p in e]
        assert min(np.linalg.norm(p - origins[k]) for p in pts) < 1e-9
        assert min(np.linalg.norm(p - origins[k + 1]) for p in pts) < 1e-9
        assert len(segs) <= 2
    if convention == "standard":
        # the first segment of a link runs along the joint axis by d_i (DH offset)
        for k, F in enumerate(frames, start=1):
            s = f"link{k}_0"
            if s in M and abs(mech.dh["d"][k - 1]) > 1e-6:
                assert abs(abs(M[s].rotation[:, 2] @ F[:3, 2]) - 1) < 1e-9
                assert abs(2 * objs[s].geometry.halfLength - abs(mech.dh["d"][k - 1])) < 1e-9


def test_dh_geometry_sizes_scale_with_the_arm(tmp_path):
    small = ft.load(write_random_dh(tmp_path, 3, "standard", scale=1.0, base=None))
    large = ft.load(write_random_dh(tmp_path, 3, "standard", scale=10.0, base=None))
    s1 = geometry.chain_sizes(small)
    s2 = geometry.chain_sizes(large)
    assert abs(s2.scale / s1.scale - 10) < 1e-6
    assert abs(s2.joint_radius / s1.joint_radius - 10) < 1e-6


def test_prismatic_joint_is_a_box(tmp_path):
    path = tmp_path / "rp.csv"
    path.write_text(format_dh_table([0.5, 1.0, -0.3, 0.7, 0.2, 1.1, 0.0], [0.3] * 7,
                                    [0.0] * 7, [0.2] * 7, types="RRPRRRR"))
    mech = ft.load(path)
    gm, _ = geometry.chain_geometry(mech, compute_marks(mech, mech.q0))
    shapes = {o.name: type(o.geometry).__name__ for o in gm.geometryObjects}
    assert shapes["joint_joint3"] == "Box"
    assert shapes["joint_joint1"] == "Cylinder"


def test_strut_geometry_lies_on_each_strut_line():
    mech = ft.load("table3-gsp8")
    marks = compute_marks(mech, mech.q0, ["strut4"])
    model, gm, sizes = geometry.strut_geometry(mech, marks)
    objs = {o.name: o for o in gm.geometryObjects}
    base, top, s = geometry.strut_endpoints(mech.struts)
    for i, name in enumerate(mech.joint_names):
        n_i = mech.struts[i, :3] / np.linalg.norm(mech.struts[i, :3])
        r_i = mech.struts[i, 3:]
        M = objs[f"strut_{name}"].placement
        np.testing.assert_allclose(M.translation, r_i, atol=1e-12)  # centred at r_i
        assert abs(abs(M.rotation[:, 2] @ n_i) - 1) < 1e-12  # along n_i
        assert abs(2 * objs[f"strut_{name}"].geometry.halfLength - 2 * s) < 1e-12
        np.testing.assert_allclose(objs[f"base_{name}"].placement.translation, base[i])
        np.testing.assert_allclose(objs[f"platform_{name}"].placement.translation, top[i])
        want = colors.FAILED if name == "strut4" else colors.JOINT
        np.testing.assert_allclose(objs[f"strut_{name}"].meshColor, want.array)
    assert model.njoints == 1


def test_urdf_joint_axes_come_from_pinocchio(panda):
    mech = panda
    axes = geometry.joint_axes(mech)
    # every Panda arm joint turns about its own z axis
    for a in axes:
        np.testing.assert_allclose(np.abs(a), [0, 0, 1], atol=1e-12)


# -------------------------------------------------------------------- static scenes
def test_scene_colours_camera_and_standalone_page():
    s = ft.viewer.scene("table2-7r", failed=["joint3"])
    cmds = scene_commands(s.html)
    assert len(cmds) > 20
    cols = object_colors(cmds)
    joint = {p.rsplit("/", 1)[-1]: c for p, c in cols.items() if "/joint_" in p}
    assert joint["joint_joint3"] == rgb_int(colors.FAILED)
    assert joint["joint_joint1"] == rgb_int(colors.JOINT)
    assert len(joint) == 7
    # the camera: scene shifted so the arm's centre is at the orbit target (the origin)
    shift = [c for c in cmds if c["type"] == "set_transform" and c["path"] == "/meshcat"]
    assert len(shift) == 1
    np.testing.assert_allclose(np.array(shift[0]["matrix"])[12:15], -s.info.center, atol=1e-6)
    cam = [c for c in cmds if c["type"] == "set_property" and c["property"] == "position"]
    assert cam and cam[0]["path"] == "/Cameras/default/rotated/<object>"
    pos = np.array(cam[0]["value"])
    assert np.linalg.norm(pos) > s.info.radius  # outside the arm's bounding sphere
    np.testing.assert_allclose([pos[0], -pos[2], pos[1]], s.info.camera - s.info.center,
                               atol=1e-9)
    # standalone: the viewer's JavaScript inlined, no external scripts, title and key
    assert "<script src" not in s.html and "MeshCat.Viewer" in s.html
    assert "<title>table2-7r - fault-tolerance</title>" in s.html
    assert 'id="ft-legend"' in s.html and "failed: joint3" in s.html
    assert s._repr_html_().startswith("<div") and "srcdoc=" in s._repr_html_()
    assert '"' not in s.iframe().split('srcdoc="', 1)[1].split('" style=', 1)[0]


@pytest.mark.slow
def test_panda_scene_has_meshes_and_a_red_failed_link(panda_meshes):
    panda = panda_meshes
    s = ft.viewer.scene(panda, failed=["panda_joint4"])
    cmds = scene_commands(s.html)
    meshes = [c for c in cmds if c["type"] == "set_object"
              and c["object"]["object"].get("type") == "_meshfile_object"]
    assert len(meshes) >= 8  # the Panda's Collada meshes
    cols = object_colors(cmds)
    link4 = [c for p, c in cols.items() if p.endswith("/visuals/panda_link4_0")]
    assert link4 == [0xDB1414]
    marker = [c for p, c in cols.items() if p.endswith("marker_panda_joint4")]
    assert marker == [rgb_int(colors.FAILED)]
    assert s.info.kind == "meshes"


def test_jacobian_source_has_no_geometry():
    with pytest.raises(ViewerError, match="no geometry"):
        ft.viewer.scene("eq11-jacobian")


def test_mechanism_with_load_options_is_rejected():
    mech = ft.load("table2-7r")
    with pytest.raises(InputError, match="load options"):
        ft.viewer.scene(mech, tip="tip")


def test_view_html_writes_the_file(tmp_path, capsys):
    out = tmp_path / "arm.html"
    result = ft.view("table4-8r", worst=2, html=out)
    err = capsys.readouterr().err
    assert out.read_text() == result.html and result.path == out
    assert "colour key for table4-8r" in err and f"wrote {out}" in err
    assert not list(tmp_path.glob(".*"))  # no temporary file left


def test_recorder_rejects_nothing_and_replays_meshcat_html():
    vis = recording_visualizer()
    page = vis.static_html()
    assert "MeshCat.Viewer" in page and "fetch(" not in page.split("new MeshCat.Viewer")[1]


# --------------------------------------------------------------------------- server
@pytest.mark.slow
def test_server_listens_on_loopback_only_and_serves_the_scene():
    import tornado.ioloop
    import tornado.websocket
    import umsgpack

    server = ft.viewer.serve("table2-7r", failed=["joint3"], port=0)
    try:
        assert server.url == f"http://127.0.0.1:{server.port}/static/"
        addrs = listening_addresses(server.port)
        assert addrs == ["127.0.0.1"], addrs
        assert server.zmq_url.startswith("tcp://127.0.0.1:")
        zport = int(server.zmq_url.rsplit(":", 1)[1])
        assert listening_addresses(zport) == ["127.0.0.1"]
        ip = non_loopback_ipv4()
        if ip is not None:
            with pytest.raises(OSError):
                socket.create_connection((ip, server.port), timeout=2).close()
        page = urllib.request.urlopen(server.url, timeout=10).read().decode()
        assert "main.min.js" in page

        # a browser that connects after the scene was sent gets all of it (no wait()): the
        # same commands as the exported page of the same scene, and nothing more
        static = scene_commands(ft.viewer.scene("table2-7r", failed=["joint3"]).html)

        async def receive() -> list:
            import asyncio

            ws = await tornado.websocket.websocket_connect(f"ws://127.0.0.1:{server.port}/")
            msgs = []
            while len(msgs) < len(static):
                m = await asyncio.wait_for(ws.read_message(), timeout=30)
                if m is None:
                    break
                msgs.append(umsgpack.unpackb(m))
            try:
                extra = await asyncio.wait_for(ws.read_message(), timeout=0.3)
            except asyncio.TimeoutError:
                extra = None
            assert extra is None, umsgpack.unpackb(extra)
            assert server.browsers == 1
            assert server.wait_for_browser(timeout=1)
            assert server.visualizer.wait() == "ok"  # no ZMQ "wait" request
            ws.close()
            return msgs

        msgs = tornado.ioloop.IOLoop().run_sync(receive, timeout=60)
        key = lambda c: (c["type"], c["path"])  # noqa: E731
        assert sorted(map(key, msgs)) == sorted(map(key, static))
        paths = {m["path"] for m in msgs if m["type"] == "set_object"}
        assert any(p.endswith("/joint_joint3") for p in paths)
        assert object_colors(msgs)[next(p for p in paths if p.endswith("/joint_joint3"))] == \
            rgb_int(colors.FAILED)
        # the live visualizer keeps working after a browser connected
        server.visualizer["/meshcat/extra"].set_property("visible", True)
        end = time.monotonic() + 10
        while server.browsers and time.monotonic() < end:  # the browser has gone
            time.sleep(0.05)
        assert not server.wait_for_browser(timeout=0.2)
    finally:
        server.close()
    assert not server.running
    assert listening_addresses(server.port) == []


def test_port_in_use_is_a_clear_error(run_cli):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        code, out, err = run_cli("view", "table2-7r", "--no-open", "--port", str(port))
        assert code == 2
        assert err.startswith("error: ") and f"127.0.0.1:{port}" in err and "--port" in err
        with pytest.raises(ViewerError, match="in use"):
            ft.viewer.serve("table2-7r", port=port)


def test_bad_port_number(run_cli):
    code, _, err = run_cli("view", "table2-7r", "--no-open", "--port", "70000")
    assert code == 2 and "0..65535" in err


# ------------------------------------------------------------------------------ CLI
def test_cli_html_export(tmp_path, run_cli):
    out = tmp_path / "gsp.html"
    code, stdout, err = run_cli("view", "table1-gsp7", "--failed", "strut2", "--html", str(out))
    assert code == 0 and stdout == ""
    assert "failed: strut2" in err and "rho = 0.378" in err
    cmds = scene_commands(out.read_text())
    cols = object_colors(cmds)
    assert [c for p, c in cols.items() if p.endswith("/strut_strut2")] == [rgb_int(colors.FAILED)]


@pytest.mark.parametrize(
    "argv, message",
    [
        (["table2-7r", "--failed", "joint3,nope"], "unknown joint 'nope'; valid joints: joint1"),
        (["eq26-jacobian"], "no geometry"),
        (["table2-7r", "--worst", "0"], "--worst"),
        (["table2-7r", "--q", "1,2"], "7 joints"),
    ],
)
def test_cli_bad_input_leaves_no_file(tmp_path, run_cli, argv, message):
    out = tmp_path / "x.html"
    code, stdout, err = run_cli("view", *argv, "--html", str(out))
    assert code == 2 and stdout == ""
    assert err.startswith("error: ") and message in err and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []


def test_cli_html_in_missing_directory(tmp_path, run_cli):
    code, _, err = run_cli("view", "table2-7r", "--html", str(tmp_path / "no" / "x.html"))
    assert code == 2 and "does not exist" in err
    code, _, err = run_cli("view", "table2-7r", "--html", str(tmp_path / "x.png"))
    assert code == 2 and ".html" in err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
def test_cli_serves_on_loopback_until_interrupted():
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    # a subprocess: the point is a real server process stopped by SIGINT
    proc = subprocess.Popen(
        [*CLI, "view", "table4-8r", "--worst", "2", "--no-open", "--port", "0"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=ROOT,
    )
    try:
        url = proc.stdout.readline().strip()
        m = re.fullmatch(r"http://127\.0\.0\.1:(\d+)/static/", url)
        assert m, (url, proc.stderr.read() if proc.poll() is not None else "")
        port = int(m.group(1))
        assert listening_addresses(port) == ["127.0.0.1"]
        assert "main.min.js" in urllib.request.urlopen(url, timeout=10).read().decode()
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, err
    assert "worst case of 2 failures" in err and "stopped" in err and "Traceback" not in err
    time.sleep(0.1)
    assert listening_addresses(port) == []


URDF_NO_MESHES = """<?xml version="1.0"?>
<robot name="bare4">
  <link name="base"/>
  <link name="l1"/><link name="l2"/><link name="l3"/><link name="l4"/><link name="tool"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.3"/><axis xyz="0 0 1"/>{LIMIT}</joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0 0 0.2"/><axis xyz="0 1 0"/>{LIMIT}</joint>
  <joint name="j3" type="revolute"><parent link="l2"/><child link="l3"/>
    <origin xyz="0.4 0 0"/><axis xyz="0 1 0"/>{LIMIT}</joint>
  <joint name="j4" type="revolute"><parent link="l3"/><child link="l4"/>
    <origin xyz="0.3 0 0"/><axis xyz="1 0 0"/>{LIMIT}</joint>
  <joint name="tool_joint" type="fixed"><parent link="l4"/><child link="tool"/>
    <origin xyz="0.1 0 0"/></joint>
</robot>
""".replace("{LIMIT}", '<limit lower="-3" upper="3" effort="1" velocity="1"/>')


def test_urdf_without_meshes_gets_generated_geometry(tmp_path):
    path = tmp_path / "bare4.urdf"
    path.write_text(URDF_NO_MESHES)
    mech = ft.load(path, tip="tool", task="position")
    q = np.array([0.3, -0.4, 0.9, 0.2])
    s = ft.viewer.scene(mech, q, failed=["j2"])
    assert s.info.kind == "chain"
    cols = object_colors(scene_commands(s.html))
    assert [c for p, c in cols.items() if p.endswith("/joint_j2")] == [rgb_int(colors.FAILED)]
    # the joint cylinders follow the URDF axes (from Pinocchio), not z
    gm, _ = geometry.chain_geometry(mech, s.marks)
    M = placements(mech, gm, q)
    import pinocchio as pin

    data = mech.model.createData()
    pin.forwardKinematics(mech.model, data, mech.configuration(q))
    for name, jid, local_axis in zip(mech.joint_names, mech.joint_ids,
                                     [[0, 0, 1], [0, 1, 0], [0, 1, 0], [1, 0, 0]]):
        world_axis = data.oMi[jid].rotation @ np.array(local_axis, float)
        assert abs(abs(M[f"joint_{name}"].rotation[:, 2] @ world_axis) - 1) < 1e-9
        np.testing.assert_allclose(M[f"joint_{name}"].translation, data.oMi[jid].translation)


def test_non_redundant_robot_is_shown_with_a_note(tmp_path):
    path = tmp_path / "bare4.urdf"
    path.write_text(URDF_NO_MESHES)
    mech = ft.load(path, tip="tool")  # spatial: 4 joints for 6 task dimensions
    s = ft.viewer.scene(mech, failed=["j1"])
    assert s.marks.critical == () and s.marks.failed_rho is None
    assert any("not redundant" in n for n in s.marks.notes)
    assert "note: critical joints not computed" in s.legend


def test_view_serves_until_interrupted_and_closes(monkeypatch, capsys):
    from fault_tolerance.viewer.server import ViewerServer

    seen = {}

    def interrupt(self, poll=0.2):
        seen["server"] = self
        seen["addrs"] = listening_addresses(self.port)
        raise KeyboardInterrupt

    monkeypatch.setattr(ViewerServer, "serve_forever", interrupt)
    assert ft.view("table1-gsp7", failed="strut3", port=0, open_browser=False) is None
    err = capsys.readouterr().err
    assert seen["addrs"] == ["127.0.0.1"]
    assert not seen["server"].running
    assert f"{seen['server'].url}\n" in err and "failed: strut3" in err and "stopped" in err
