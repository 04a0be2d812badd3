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
"half_length", "half": [hx, hy, hz]}, "seconds": s}, and optionally "palm": true
(the plane z = 0, which only the object touches) and "free": {"mass": kg,
"inertia": [Ix, Iy, Iz] about the object's own axes} (the object moves under
gravity from the given pose, at rest, rather than being fixed), and "control":
per finger {"kp", "kv", "target" (q3d, rad), "pulleys": [r1, r2], "spring" (k),
"pretension" (T0), "limits": [lo, hi], "limit_stiffness", "limit_damping"}. With
"control", each finger's torques are not held constant: every step they are the
paper's phase-2 law, computed here from MuJoCo's own state and bias forces, with
the passive tendons and the joint stops; "torques" is then ignored.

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
(normal, N)}], "palm": [{"point", "force"}], "centre": the object's centre,
"velocity": the largest joint speed} at the end.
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


def object_geom(o, mu, free):
    ax = o["axes"]
    pose = f'pos="{vec(o["centre"])}" xyaxes="{vec(ax[0])} {vec(ax[1])}"'
    common = f'contype="0" conaffinity="2" friction="{mu!r} 0 0" condim="3"'
    if o["shape"] == "cylinder":
        size = f'{o["radius"]!r} {o["half_length"]!r}'
    elif o["shape"] == "box":
        size = vec(o["half"])
    else:
        size = repr(o["radius"])
    if free is None:
        return f'<geom name="object" type="{o["shape"]}" size="{size}" {pose} {common}/>'
    # A free body in the object's pose, its geom and principal axes along the body's.
    return f"""<body name="object" {pose}>
      <freejoint/>
      <inertial pos="0 0 0" mass="{free['mass']!r}" diaginertia="{vec(free['inertia'])}"/>
      <geom name="object" type="{o["shape"]}" size="{size}" mass="0" {common}/>
    </body>"""


def palm_geom(mu):
    """The plane z = 0, touching the object only (its bit is the links')."""
    return (f'<geom name="palm" type="plane" size="0 0 1" contype="2" conaffinity="0" '
            f'friction="{mu!r} 0 0" condim="3"/>')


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
    {object_geom(spec["object"], mu, spec.get("free"))}
    {palm_geom(mu) if spec.get("palm") else ""}{''.join(bodies)}
  </worldbody>
</mujoco>"""


def limit_torque(q, w, lo, hi, k, b):
    """The one-sided penalty of a joint stop."""
    if q < lo:
        return max(0.0, k * (lo - q) - b * w)
    if q > hi:
        return min(0.0, k * (hi - q) - b * w)
    return 0.0


def phase_two(c, q, w, bias):
    """The joint torques of the phase-2 impedance law (corrected: it pulls the distal
    towards its target and compensates the bias forces minus the passive tendons'),
    the passive tendons and the stops, at joint angles q, speeds w and MuJoCo's bias
    forces H + G."""
    r1, r2 = c["pulleys"]
    k, t0 = c["spring"], c["pretension"]
    t1 = t0 - k * (r1 * q[0] - r2 * q[1])
    t2 = t0 + k * r1 * q[0]
    passive = [r1 * (t1 - t2), -r2 * t1]
    fa = c["kp"] * (c["target"] - q[1]) - c["kv"] * w[1] + (bias[1] - passive[1]) / r2
    fa = max(fa, 0.0)
    lo, hi = c["limits"]
    stops = [limit_torque(q[j], w[j], lo, hi, c["limit_stiffness"], c["limit_damping"])
             for j in range(2)]
    return [r * fa + p + s for r, p, s in zip((r1, r2), passive, stops)]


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
    control = spec.get("control")
    for _ in range(int(round(spec["seconds"] / model.opt.timestep))):
        if control is None:
            mujoco.mj_step(model, data)
            continue
        # The law reads this step's state and bias forces, as the hand's does.
        mujoco.mj_step1(model, data)
        for i, c in enumerate(control):
            q = [data.qpos[a] for a in adr[i]]
            w = [data.qvel[d] for d in dof[i]]
            bias = [data.qfrc_bias[d] for d in dof[i]]
            for k, tau in enumerate(phase_two(c, q, w, bias)):
                data.qfrc_applied[dof[i][k]] = tau
        mujoco.mj_step2(model, data)
    links = {model.geom(f"f{i}_{k}").id: (i, k) for i in range(n) for k in range(3)}
    palm = model.geom("palm").id if spec.get("palm") else None
    contacts = []
    on_palm = []
    force = np.zeros(6)
    for c in range(data.ncon):
        con = data.contact[c]
        mujoco.mj_contactForce(model, data, c, force)
        if palm in (con.geom1, con.geom2):
            on_palm.append({"point": con.pos.tolist(), "force": float(force[0])})
            continue
        if con.geom1 in links:
            link, sign = links[con.geom1], 1.0
        else:
            link, sign = links[con.geom2], -1.0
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
        "palm": on_palm,
        "centre": data.geom("object").xpos.tolist(),
    }))


main()
