"""The MuJoCo transfer bench with the release policies: friction, transfer, bump, late receiver, faults."""

from __future__ import annotations

import numpy as np
import pytest

from robot_handover.control.grip_actuation import ForceGripActuator
from robot_handover.control.load_estimation import G, WristForceLoadEstimator
from robot_handover.control.parts import ReleaseCommand
from robot_handover.control.release import GripForceRelease, GripForceReleaseConfig
from robot_handover.control.release_baselines import TimerRelease
from robot_handover.eval.transfer_metrics import episode_transfer_metrics
from robot_handover.sim.transfer_bench import BenchConfig, TransferBench

MASS = 0.408  # 003's 4 N bottle
HUMAN = GripForceReleaseConfig.human()


class ConstantGrip:
    """Squeezes with a fixed force and never lets go."""

    def __init__(self, force_n: float) -> None:
        self.force_n = force_n

    def reset(self, tool_mass_kg: float, t0: float) -> None:
        pass

    def step(self, inp) -> ReleaseCommand:
        return ReleaseCommand(1.0, self.force_n, False)


def run(policy, scenario="transfer", seed=0, **kw):
    cfg = BenchConfig(tool_mass_kg=MASS, scenario=scenario, f_g0_n=HUMAN.f_g0_for(MASS), **kw)
    bench = TransferBench(cfg, seed)
    bench.prepare()
    res = bench.run(policy)
    tr = res.trace
    return res, episode_transfer_metrics(tr.t, tr.receiver_load_n, tr.tool_z_m, res.release_time_s, tr.bump,
                                         res.weight_n)


def test_friction_is_real_too_little_grip_lets_the_object_slip() -> None:
    f_min = MASS * G / (2 * 0.9)  # the bench's true pad friction is 0.9
    held, _ = run(ConstantGrip(1.5 * f_min), scenario="late", run_after_reach_s=0.4)
    slipped, _ = run(ConstantGrip(0.5 * f_min), scenario="late", run_after_reach_s=0.4)
    z_h, z_s = held.trace.tool_z_m, slipped.trace.tool_z_m
    assert abs(z_h[-1] - z_h[0]) < 1e-3
    assert z_s[0] - z_s[-1] > 0.05  # well past the pads: it fell out of the grip


def test_gripforce_wrist_force_transfer_is_human_like() -> None:
    merl = []
    for seed in (0, 1, 2):
        pol = GripForceRelease(HUMAN, WristForceLoadEstimator(), ForceGripActuator())
        res, m = run(pol, seed=seed)
        assert res.release_time_s is not None and not m["dropped"]
        assert 0.3 <= m["transfer_time_s"] <= 0.7  # humans ~0.5 s (003 §VI-D)
        merl.append(m["merl_percent"])
        # The grip followed the load: just before the release the pads squeezed about f_ZLG.
        i = np.searchsorted(res.trace.t, res.release_time_s) - 5
        assert res.trace.grip_true_n[i] == pytest.approx(HUMAN.f_zlg_n, abs=0.6)
    assert float(np.mean(merl)) <= 10.0  # PR2 10.7 %, humans ~2 % (003 §VI-D)
    assert max(merl) < 15.0


@pytest.mark.parametrize("guard", [True, False])
def test_bump_releases_only_without_the_guard(guard: bool) -> None:
    pol = GripForceRelease(GripForceReleaseConfig.human(accel_guard=guard, load_rate_guard=guard), WristForceLoadEstimator(),
                           ForceGripActuator())
    res, m = run(pol, scenario="bump", seed=2)
    assert res.trace.bump.any()  # the obstacle did hit the tool
    if guard:
        assert not m["released_on_bump"] and not m["dropped"]
        assert res.release_time_s is not None and res.release_time_s > 0.0  # later, to the receiver
    else:
        assert m["released_on_bump"] and m["dropped"]


def test_timer_drops_the_tool_for_a_late_receiver_gripforce_waits() -> None:
    _, m_timer = run(TimerRelease(ForceGripActuator(), grip=HUMAN), scenario="late", seed=3)
    assert m_timer["dropped"]
    res, m_gf = run(GripForceRelease(HUMAN, WristForceLoadEstimator(), ForceGripActuator()), scenario="late", seed=3)
    assert not m_gf["dropped"] and res.release_time_s > 1.5  # after the late grasp


def test_nan_load_signal_in_the_loop_holds_and_reports() -> None:
    pol = GripForceRelease(HUMAN, WristForceLoadEstimator(), ForceGripActuator())
    res, m = run(pol, seed=4, fault_at_s=0.1, fault_kind="nan", run_after_reach_s=2.0)
    assert res.release_time_s is None and not m["dropped"]
    assert res.faults and "not finite" in res.faults[0]
