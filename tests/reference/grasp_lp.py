#!/usr/bin/env python3
"""An independent reference for the grasp's disturbance limits
(src/gripper/quality.rs): the same linear programs, solved by COIN-OR CLP through OR-Tools.
(GLOP, OR-Tools' own simplex, reported one of these feasible, bounded programs
as unbounded; CLP and PDLP agree on it.)

    python3 tests/reference/grasp_lp.py < problems.json

Input: a JSON list of problems, each {"wrenches": [[...D numbers], ...],
"contact_of": [contact index per wrench], "max_normal_force": [N per contact],
"load": [D], "direction": [D]}. For each: variables lambda_k >= 0 (a primitive
wrench's normal force) and t >= 0; sum lambda_k w_k + t direction = -load, per contact
sum lambda_k <= its bound. Prints a JSON list: for each problem, null when the load
alone cannot be balanced (t fixed at 0 infeasible), else the largest t.
"""
import json
import sys

from ortools.linear_solver import pywraplp


def solve(p, with_t):
    s = pywraplp.Solver.CreateSolver("CLP")
    lam = [s.NumVar(0.0, s.infinity(), f"l{k}") for k in range(len(p["wrenches"]))]
    t = s.NumVar(0.0, s.infinity() if with_t else 0.0, "t")
    dim = len(p["load"])
    for r in range(dim):
        s.Add(sum(l * w[r] for l, w in zip(lam, p["wrenches"])) + t * p["direction"][r]
              == -p["load"][r])
    for i, bound in enumerate(p["max_normal_force"]):
        s.Add(sum(l for l, c in zip(lam, p["contact_of"]) if c == i) <= bound)
    s.Maximize(t)
    status = s.Solve()
    if status == pywraplp.Solver.INFEASIBLE:
        return None
    if status != pywraplp.Solver.OPTIMAL:
        sys.exit(f"CLP status {status}")
    return t.solution_value()


def main():
    problems = json.load(sys.stdin)
    out = []
    for p in problems:
        out.append(None if solve(p, False) is None else solve(p, True))
    print(json.dumps(out))


main()
