#!/usr/bin/env python3
"""An independent reference for the hand's kinematics in the palm
(src/gripper/spatial.rs): the same hand written as MJCF and placed by MuJoCo.

    python3 tests/reference/mujoco_hand.py < hand.json

Input: {"lengths": [knuckle, middle, distal] (m), "mounts": [{"base": [x, y, z],
"heading": rad}, ...], "poses": [[[spread, q2, q3] per finger], ...]}.

Each finger is a body at its base, turned by its heading about the palm normal z,
with a hinge about z (the spread); the knuckle is a capsule along z; the middle and
distal bodies sit at the end of the link before, each with a hinge about the local
y axis (so that a positive angle curls the finger towards the local x, its closing
direction); a site marks the fingertip.

Prints one JSON list per pose: for each finger {"base", "middle_joint",
"distal_joint", "tip", "axis"} in the world (palm) frame, from mj_kinematics.
"""
import json
import sys

import mujoco


def mjcf(lengths, mounts):
    l1, l2, l3 = lengths
    bodies = []
    for i, m in enumerate(mounts):
        x, y, z = m["base"]
        bodies.append(f"""
      <body name="f{i}" pos="{x!r} {y!r} {z!r}" euler="0 0 {m['heading']!r}">
        <joint name="f{i}_spread" type="hinge" axis="0 0 1"/>
        <geom type="capsule" fromto="0 0 0 0 0 {l1!r}" size="0.006" mass="0.05"/>
        <body name="f{i}_middle" pos="0 0 {l1!r}">
          <joint name="f{i}_q2" type="hinge" axis="0 1 0"/>
          <geom type="capsule" fromto="0 0 0 0 0 {l2!r}" size="0.006" mass="0.05"/>
          <body name="f{i}_distal" pos="0 0 {l2!r}">
            <joint name="f{i}_q3" type="hinge" axis="0 1 0"/>
            <geom type="capsule" fromto="0 0 0 0 0 {l3!r}" size="0.006" mass="0.04"/>
            <site name="f{i}_tip" pos="0 0 {l3!r}"/>
          </body>
        </body>
      </body>""")
    return f"""<mujoco>
  <compiler angle="radian"/>
  <worldbody>
    <body name="palm">{''.join(bodies)}
    </body>
  </worldbody>
</mujoco>"""


def main():
    spec = json.load(sys.stdin)
    model = mujoco.MjModel.from_xml_string(mjcf(spec["lengths"], spec["mounts"]))
    data = mujoco.MjData(model)
    out = []
    for pose in spec["poses"]:
        for i, (spread, q2, q3) in enumerate(pose):
            for name, value in (("spread", spread), ("q2", q2), ("q3", q3)):
                data.qpos[model.joint(f"f{i}_{name}").qposadr[0]] = value
        mujoco.mj_kinematics(model, data)
        fingers = []
        for i in range(len(spec["mounts"])):
            fingers.append({
                "base": data.body(f"f{i}").xpos.tolist(),
                "middle_joint": data.body(f"f{i}_middle").xpos.tolist(),
                "distal_joint": data.body(f"f{i}_distal").xpos.tolist(),
                "tip": data.site(f"f{i}_tip").xpos.tolist(),
                "axis": data.xaxis[model.joint(f"f{i}_q2").id].tolist(),
            })
        out.append(fingers)
    print(json.dumps(out))


main()
