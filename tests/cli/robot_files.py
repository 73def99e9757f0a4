"""Small robots the CLI tests write to files: a 7R DH table, a 4-joint planar URDF chain."""

from __future__ import annotations

ARM7 = ("alpha,a,theta,d\n1.5708,0,0,0.3\n-1.5708,0,0,0\n1.5708,0,0,0.4\n-1.5708,0,0,0\n"
        "1.5708,0,0,0.3\n-1.5708,0,0,0\n0,0,0,0.1\n")


def chain_urdf(axis2="0 0 1", limits3=("-1", "1"), name="arm", joint="j"):
    """A 4-joint planar chain; joint 2's axis and joint 3's limits can be set."""
    joints = []
    for k in range(1, 5):
        axis = axis2 if k == 2 else "0 0 1"
        lo, hi = limits3 if k == 3 else ("-1", "1")
        joints.append(
            f"<joint name='{joint}{k}' type='revolute'><parent link='l{k - 1}'/>"
            f"<child link='l{k}'/><origin xyz='{0 if k == 1 else 1} 0 0'/><axis xyz='{axis}'/>"
            f"<limit lower='{lo}' upper='{hi}' effort='1' velocity='1'/></joint>")
    links = "".join(f"<link name='l{k}'/>" for k in range(5))
    return f"<robot name='{name}'>{links}{''.join(joints)}</robot>"
