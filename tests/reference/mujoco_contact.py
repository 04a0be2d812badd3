#!/usr/bin/env python3
"""An independent reference for the 3D hand's contacts (src/gripper/hand3d.rs): the
same three fingers, their links as capsules, and the fixed object, written as MJCF
and left by MuJoCo to come to rest under constant joint torques.

    python3 tests/reference/mujoco_contact.py < contact.json

Input: {"lengths": [knuckle, middle, distal] (m), "masses": [..] (kg),
"link_radius": m, "mu": friction, "gravity": [x, y, z] (m/s^2),
"mounts": [{"base": [x, y, z], "heading": rad, "spread": rad}, ...],
"start": [[q2, q3] per finger] (rad), "torques": [[tau2, tau3] per finger] (N m),
"object": {"shape": "cylinder"|"box"|"sphere", "centre": [x, y, z],
"axes": [[x], [y], [z]] (the object's own axes in the palm frame), "radius",
"half_length", "half": [hx, hy, hz]}, "seconds": s}.

The fingers are built as in mujoco_rollout.py (mujoco_fingers.py), with a capsule on every link and a
little joint damping so that they come to rest. Only link-object contacts are
generated: the links' contype and the object's conaffinity share one bit, and no
other pair does. Contacts are MuJoCo's own: soft constraints with Coulomb's
circular friction cone (cone="elliptic", condim 3, the given mu), as asmplan's
friction is, rather than MuJoCo's default pyramid, which holds less along its
diagonals. Their forces differ from a penalty model's; what must agree is which
links touch, and the sign and size of their forces.

Prints {"q": [[q2, q3] per finger], "contacts": [{"finger", "link" (0 knuckle, 1
middle, 2 distal), "point", "normal" (from the link into the object), "force"
(normal, N)}]} at the end.
"""
import json
import sys

import mujoco
import numpy as np

from mujoco_fingers import joints, rod



def capsule(name, length, radius, mu):
    return (f'<geom name="{name}" type="capsule" fromto="0 0 0 0 0 {length!r}" '
            f'size="{radius!r}" contype="2" conaffinity="0" mass="0" '
            f'friction="{mu!r} 0 0" condim="3"/>')


def vec(v):
    return " ".join(repr(float(x)) for x in v)


def object_geom(o, mu):
    ax = o["axes"]
    pose = f'pos="{vec(o["centre"])}" xyaxes="{vec(ax[0])} {vec(ax[1])}"'
    common = f'contype="0" conaffinity="2" friction="{mu!r} 0 0" condim="3"'
    if o["shape"] == "cylinder":
        size = f'{o["radius"]!r} {o["half_length"]!r}'
    elif o["shape"] == "box":
        size = vec(o["half"])
    else:
        size = repr(o["radius"])
    return f'<geom name="object" type="{o["shape"]}" size="{size}" {pose} {common}/>'


def mjcf(spec):
    l1, l2, l3 = spec["lengths"]
    _, m2, m3 = spec["masses"]
    r = spec["link_radius"]
    mu = spec["mu"]
    g = spec["gravity"]
    bodies = []
    for i, m in enumerate(spec["mounts"]):
        bodies.append(f"""
    <body name="f{i}" pos="{vec(m['base'])}" euler="0 0 {m['heading'] + m['spread']!r}">
      {capsule(f"f{i}_0", l1, r, mu)}
      <body name="f{i}_middle" pos="0 0 {l1!r}">
        <joint name="f{i}_q2" type="hinge" axis="0 1 0" damping="0.02"/>
        {rod(l2, m2)}
        {capsule(f"f{i}_1", l2, r, mu)}
        <body name="f{i}_distal" pos="0 0 {l2!r}">
          <joint name="f{i}_q3" type="hinge" axis="0 1 0" damping="0.02"/>
          {rod(l3, m3)}
          {capsule(f"f{i}_2", l3, r, mu)}
        </body>
      </body>
    </body>""")
    return f"""<mujoco>
  <compiler angle="radian"/>
  <option timestep="0.0005" gravity="{vec(g)}" cone="elliptic"/>
  <worldbody>
    {object_geom(spec["object"], spec["mu"])}{''.join(bodies)}
  </worldbody>
</mujoco>"""


def main():
    spec = json.load(sys.stdin)
    model = mujoco.MjModel.from_xml_string(mjcf(spec))
    data = mujoco.MjData(model)
    n = len(spec["mounts"])
    dof, adr = joints(model, n)
    for i in range(n):
        for k in range(2):
            data.qpos[adr[i][k]] = spec["start"][i][k]
            data.qfrc_applied[dof[i][k]] = spec["torques"][i][k]
    for _ in range(int(round(spec["seconds"] / model.opt.timestep))):
        mujoco.mj_step(model, data)
    links = {model.geom(f"f{i}_{k}").id: (i, k) for i in range(n) for k in range(3)}
    contacts = []
    force = np.zeros(6)
    for c in range(data.ncon):
        con = data.contact[c]
        if con.geom1 in links:
            link, sign = links[con.geom1], 1.0
        else:
            link, sign = links[con.geom2], -1.0
        mujoco.mj_contactForce(model, data, c, force)
        contacts.append({
            "finger": link[0],
            "link": link[1],
            "point": con.pos.tolist(),
            "normal": (sign * con.frame[:3]).tolist(),
            "force": float(force[0]),
        })
    print(json.dumps({
        "q": [[data.qpos[a[0]], data.qpos[a[1]]] for a in adr],
        "velocity": float(np.abs(data.qvel).max()),
        "contacts": contacts,
    }))


main()
