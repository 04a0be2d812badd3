#!/usr/bin/env python3
"""An independent reference for the 3D hand's dynamics without contact
(src/gripper/hand3d.rs): the same three fingers written as MJCF and integrated by
MuJoCo's RK4, each joint driven by a constant torque.

    python3 tests/reference/mujoco_rollout.py < rollout.json

Input: {"lengths": [knuckle, middle, distal] (m), "masses": [..] (kg),
"mounts": [{"base": [x, y, z], "heading": rad, "spread": rad}, ...],
"torques": [[tau2, tau3] per finger] (N m), "gravity": [x, y, z] (m/s^2),
"dt": s, "steps": n, "every": n}.

Each finger is a body at its base turned by heading + spread about the palm normal
z (the spread joint is held, so it is not a joint here); the knuckle is fixed; the
middle and distal links are uniform rods (mass at mid-length, m l^2 / 12 about it)
on hinges about the local y axis. Contacts are disabled.

Prints [[q2, q3] per finger] every `every` steps from t = 0, as a JSON list.
"""
import json
import sys

import mujoco

from mujoco_fingers import joints, rod



def mjcf(spec):
    l1, l2, l3 = spec["lengths"]
    _, m2, m3 = spec["masses"]
    g = spec["gravity"]
    bodies = []
    for i, m in enumerate(spec["mounts"]):
        x, y, z = m["base"]
        bodies.append(f"""
    <body name="f{i}" pos="{x!r} {y!r} {z!r}" euler="0 0 {m['heading'] + m['spread']!r}">
      <body name="f{i}_middle" pos="0 0 {l1!r}">
        <joint name="f{i}_q2" type="hinge" axis="0 1 0"/>
        {rod(l2, m2)}
        <body name="f{i}_distal" pos="0 0 {l2!r}">
          <joint name="f{i}_q3" type="hinge" axis="0 1 0"/>
          {rod(l3, m3)}
        </body>
      </body>
    </body>""")
    return f"""<mujoco>
  <compiler angle="radian"/>
  <option timestep="{spec['dt']!r}" integrator="RK4" gravity="{g[0]!r} {g[1]!r} {g[2]!r}">
    <flag contact="disable"/>
  </option>
  <worldbody>{''.join(bodies)}
  </worldbody>
</mujoco>"""


def main():
    spec = json.load(sys.stdin)
    model = mujoco.MjModel.from_xml_string(mjcf(spec))
    data = mujoco.MjData(model)
    n = len(spec["mounts"])
    dof, adr = joints(model, n)
    for i, (t2, t3) in enumerate(spec["torques"]):
        data.qfrc_applied[dof[i][0]] = t2
        data.qfrc_applied[dof[i][1]] = t3
    out = []
    for step in range(spec["steps"] + 1):
        if step % spec["every"] == 0:
            out.append([[data.qpos[a[0]], data.qpos[a[1]]] for a in adr])
        if step < spec["steps"]:
            mujoco.mj_step(model, data)
    print(json.dumps(out))


main()
