"""Benchmark: our DMP step and one control tick (transport step + IK step) against the
``movement_primitives`` DMP step, in the same run.

Run: ``.venv/bin/python bench/bench_dmp.py [--n 20000] [--out bench/results/bench_dmp.json]``

* "dmp step": :meth:`CartesianDMP.step` with the coupling update of R2 (filter of eq 7,
  sigmoids of eqs 8-10) -- the per-tick DMP work; f_nl is a precomputed phase table.
* "dmp step (bare)": the canonical + 3 transformation systems only.
* "transport step": :meth:`DMPTransport.step` (hand observation, coupling, DMP, slerp,
  the returned command with its 4x4 pose).
* "tick": transport step + one damped-least-squares IK step (control/ik.py) on the UR5e.
* "movement_primitives step": ``movement_primitives.dmp.DMP(n_dims=3).step`` at the same
  dt, its default integrator (``rk4-cython``) with ``int_dt = dt`` (one internal step).

Each sample times one call with ``time.perf_counter_ns``; medians over ``--n`` calls.
Budgets (issue 5): DMP step <= 20 us, tick <= 200 us median.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import time
from pathlib import Path

import numpy as np


def timed(fn, n: int, warm: int = 500) -> list[float]:
    for _ in range(warm):
        fn()
    out = []
    pc = time.perf_counter_ns
    for _ in range(n):
        a = pc()
        fn()
        out.append((pc() - a) * 1e-3)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=20000, help="timed calls per case")
    ap.add_argument("--out", type=Path, default=Path("bench/results/bench_dmp.json"))
    args = ap.parse_args()

    from movement_primitives.dmp import DMP

    from robot_handover.control.coupling import HandDistanceCoupling, paper_setting
    from robot_handover.control.dmp import CartesianDMP
    from robot_handover.control.dmp_forcing import learn_min_jerk_forcing
    from robot_handover.control.dmp_transport import DMPTransport, DMPTransportConfig
    from robot_handover.kinematics.ik import DampedLeastSquaresIK
    from robot_handover.eval.studies.transport_study import kinematic_model
    from robot_handover.geometry import R_from_axis_angle, make_T
    from robot_handover.signals import HandObservation

    dt = 0.002
    cfg = paper_setting("R2")
    forcing = learn_min_jerk_forcing(cfg.dmp)
    x0, g = np.array([0.49, 0.13, 0.34]), np.array([0.45, 0.50, 0.40])

    # our DMP step with the coupling update
    dmp = CartesianDMP(forcing.table, cfg.dmp)
    coup = HandDistanceCoupling(cfg.coupling)
    coup.reset(0.4)
    state = {"k": 0}

    def reset_if_done():
        state["k"] += 1
        if state["k"] % 1000 == 0:
            dmp.reset(x0, g)

    dmp.reset(x0, g)

    def our_step():
        coup.update(dt, 0.3)
        dmp.step(dt, 1.0 + coup.C_t, coup.c_s, 0.0, 0.0, 0.0)
        reset_if_done()

    def our_bare():
        dmp.step(dt, 1.0, 0.0, 0.0, 0.0, 0.0)
        reset_if_done()

    # movement_primitives
    mp = DMP(n_dims=3, execution_time=1.3, dt=dt, int_dt=dt, n_weights_per_dim=10)
    mp.configure(start_y=x0, goal_y=g)
    tt = np.arange(0, 1.3 + dt, dt)
    Y = x0 + (g - x0) * (10 * (tt / 1.3) ** 3 - 15 * (tt / 1.3) ** 4 + 6 * (tt / 1.3) ** 5)[:, None]
    mp.imitate(tt, Y)
    mp.configure(start_y=x0, goal_y=g)
    mp_state = {"y": x0.copy(), "yd": np.zeros(3), "k": 0}

    def mp_step():
        mp_state["y"], mp_state["yd"] = mp.step(mp_state["y"], mp_state["yd"])
        mp_state["k"] += 1
        if mp_state["k"] % 600 == 0:
            mp.reset()
            mp_state["y"], mp_state["yd"] = x0.copy(), np.zeros(3)

    # transport step and tick
    R0 = np.diag([1.0, -1.0, -1.0])
    kin = kinematic_model()
    ik = DampedLeastSquaresIK(kin)
    q = np.array(kin.q_home, float)
    T_start = ik.fk(q)
    T_goal = make_T(R_from_axis_angle([0, 0, 1], np.pi / 4) @ T_start[:3, :3], g)
    del R0
    tr = DMPTransport(DMPTransportConfig(setting="R2", z_rotation_only=True), forcing=forcing)
    palm = np.array([0.5, 0.8, 0.1])
    kp = np.broadcast_to(palm, (21, 3))
    clock = {"t": 0.0, "q": q.copy()}
    tr.reset(T_start, T_goal, 0.0)

    def transport_step():
        clock["t"] += dt
        if clock["t"] > 2.0:
            clock["t"] = dt
            tr.reset(T_start, T_goal, 0.0)
        return tr.step(clock["t"], HandObservation(clock["t"], kp, True), T_goal)

    def tick():
        cmd = transport_step()
        clock["q"], _, _ = ik.step(clock["q"], cmd.T_world_tcp_desired, max_dq=np.pi * dt)

    def ik_only():
        ik.step(clock["q"], T_goal, max_dq=np.pi * dt)

    cases = {
        "dmp_step_us": our_step,
        "dmp_step_bare_us": our_bare,
        "movement_primitives_step_us": mp_step,
        "transport_step_us": transport_step,
        "ik_step_us": ik_only,
        "tick_us": tick,
    }
    res = {}
    for name, fn in cases.items():
        samples = timed(fn, args.n)
        res[name] = {"median": statistics.median(samples), "p90": float(np.percentile(samples, 90)), "n": len(samples)}
        print(f"{name:30s} median {res[name]['median']:8.2f} us   p90 {res[name]['p90']:8.2f} us")
    ratio = res["movement_primitives_step_us"]["median"] / res["dmp_step_us"]["median"]
    print(f"movement_primitives / ours (dmp step, medians): {ratio:.1f}x")
    ok_dmp = res["dmp_step_us"]["median"] <= 20.0
    ok_tick = res["tick_us"]["median"] <= 200.0
    print(f"budget dmp step <= 20 us: {'ok' if ok_dmp else 'OVER'}; tick <= 200 us: {'ok' if ok_tick else 'OVER'}")
    out = {
        "results": res,
        "ratio_movement_primitives_over_ours": ratio,
        "budgets": {"dmp_step_us": 20.0, "tick_us": 200.0, "dmp_ok": ok_dmp, "tick_ok": ok_tick},
        "machine": {"python": platform.python_version(), "processor": platform.processor(), "machine": platform.machine()},
        "n": args.n,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=1))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
