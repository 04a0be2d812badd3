"""Forward kinematics of robot.json's waypoints by Pinocchio, an independent rigid-body
library: loads the URDF the test wrote from the MH5's published joint table, puts each
waypoint's joint angles through it, and prints, as JSON, the largest distance between
Pinocchio's flange (link_t) and robot.json's, and the largest angle between the TCP
orientation robot.json gives and the flange's rotated by the tool frame (the TCP's z
axis along the flange's x axis), and whether every TCP lies on the flange's x axis."""
import json
import sys

import numpy as np
import pinocchio as pin

urdf, robot_json = sys.argv[1], sys.argv[2]
model = pin.buildModelFromUrdf(urdf)
data = model.createData()
frame = model.getFrameId("link_t")
doc = json.load(open(robot_json))


def rpy_matrix(rx, ry, rz):
    return pin.rpy.rpyToMatrix(np.radians(rx), np.radians(ry), np.radians(rz))


tool = pin.rpy.rpyToMatrix(0.0, np.pi / 2, 0.0)
flange_err = 0.0
angle_err = 0.0
off_axis = 0.0
for w in doc["waypoints"]:
    q = np.array(w["joints_rad"])
    pin.framesForwardKinematics(model, data, q)
    m = data.oMf[frame]
    p = m.translation * 1000.0
    f = w["flange"]
    flange_err = max(flange_err, float(np.linalg.norm(p - [f["x_mm"], f["y_mm"], f["z_mm"]])))
    t = w["tcp"]
    r_tcp = rpy_matrix(t["rx_deg"], t["ry_deg"], t["rz_deg"])
    r = m.rotation @ tool
    angle_err = max(angle_err, float(np.linalg.norm(pin.log3(r.T @ r_tcp))))
    d = np.array([t["x_mm"], t["y_mm"], t["z_mm"]]) - p
    off_axis = max(off_axis, float(np.linalg.norm(d - np.dot(d, m.rotation[:, 0]) * m.rotation[:, 0])))
print(json.dumps({"waypoints": len(doc["waypoints"]), "flange_mm": flange_err,
                  "tcp_angle_rad": angle_err, "tcp_off_axis_mm": off_axis}))
