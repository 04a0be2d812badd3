#!/usr/bin/env python3
"""An independent reference for the grasp's Ferrari-Canny epsilon
(src/gripper/quality.rs): the convex hull of the same contact wrenches by Qhull
(through SciPy), and the distance from the origin to its nearest facet.

    python3 tests/reference/hull_qhull.py < wrench-sets.json

Input: a JSON list of wrench sets, each a list of D-vectors. Prints a JSON list: for
each set, the distance from the origin to the nearest facet when the origin is
strictly inside the hull, else 0.
"""
import json
import sys

import numpy as np
from scipy.spatial import ConvexHull


def main():
    out = []
    for wrenches in json.load(sys.stdin):
        hull = ConvexHull(np.array(wrenches))
        # Facets are n.x + d <= 0 inside, n a unit vector: the origin's distance is -d.
        nearest = float((-hull.equations[:, -1]).min())
        out.append(max(nearest, 0.0) if nearest > 1e-12 else 0.0)
    print(json.dumps(out))


main()
