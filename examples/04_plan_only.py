"""Plan a grasp and a presentation for a library tool, without simulating.

Shows: ``PlanRequest``, ``plan_report`` and ``format_report`` (what ``handover plan``
prints): the task-oriented grasp away from the handle and the pose the tool is presented
in, for the receiver's next task, with the tool lying where the cell lays it down.

Run:  python examples/04_plan_only.py [--tool stubby_screwdriver] [--task screw] [--strategy task]   (~10 s)
"""

import argparse

import numpy as np

import robot_handover as rh

ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("--tool", default="stubby_screwdriver", help=f"one of {', '.join(rh.list_tools())}")
ap.add_argument("--task", default="screw", help="the receiver's next task (screw, stir, cut, push, knock, ...)")
ap.add_argument("--strategy", default="task", help="task, auto, safe or typical")
args = ap.parse_args()

plan = rh.plan_report(rh.PlanRequest(tool=args.tool, task=args.task, strategy=args.strategy))
print(rh.format_report(plan))
if plan["feasible"]:
    np.set_printoptions(precision=3, suppress=True)
    print(f"gripper at the grasp, T_world_ee (4, 4) [m]:\n{np.array(plan['grasp']['T_world_ee'])}")
    print(f"tool presented, T_world_tool (4, 4) [m]:\n{np.array(plan['presentation']['T_world_tool'])}")
raise SystemExit(0 if plan["feasible"] else 1)
