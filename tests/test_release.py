"""The grip-force release controller (003 §III) on synthetic seam inputs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robot_handover.control.grip_actuation import (
    CompliantGripActuator,
    CompliantGripConfig,
    CompliantGripModel,
    ForceGripActuator,
)
from robot_handover.control.load_estimation import G, WristForceLoadEstimator, WristLoadConfig
from robot_handover.control.release import GripForceRelease, GripForceReleaseConfig, min_grip_force_n
from robot_handover.control.release_baselines import (
    DisplacementRelease,
    ForceThresholdRelease,
    TimerRelease,
)
from robot_handover.control.parts import ReleaseInputs
from robot_handover.signals import GripperState, JointState, Wrench

MASS = 0.408  # 003's 4 N bottle
GRIPPER_WEIGHT = 8.0  # N, what the gripper alone hangs on the sensor


def inputs(t: float, load_n: float, accel=(0.0, 0.0, 0.0), near_goal: bool = True, q=None,
           opening_m: float = 0.03) -> ReleaseInputs:
    """Seam inputs where the robot carries ``load_n`` of the object (force on the flange points
    down), the pads ``opening_m`` [m] apart."""
    tare = Wrench(t=0.0, force=np.array([0.0, 0.0, -(GRIPPER_WEIGHT + MASS * G)]), torque=np.zeros(3))
    w = Wrench(t=t, force=np.array([0.0, 0.0, -(GRIPPER_WEIGHT + load_n)]), torque=np.zeros(3))
    q = np.zeros(6) if q is None else np.asarray(q, dtype=float)
    js = JointState(t=t, q=q, dq=np.zeros(6), tau=np.zeros(6), q_cmd=np.zeros(6))
    gs = GripperState(t=t, opening_m=opening_m, command=1.0, force_limit_n=5.0, grip_force_n=5.0)
    return ReleaseInputs(t=t, wrench=w, wrench_tare=tare, joint=js, gripper=gs, near_goal=near_goal,
                         tcp_accel_world=np.asarray(accel, dtype=float))


def controller(**kw) -> GripForceRelease:
    c = GripForceRelease(GripForceReleaseConfig.experiment(**kw), WristForceLoadEstimator(), ForceGripActuator())
    c.reset(MASS, 0.0)
    return c


def test_min_grip_two_finger_formula() -> None:
    # 2 mu f_G = m g SF
    assert min_grip_force_n(0.5, 0.8, 2.0) == pytest.approx(0.5 * G * 2.0 / (2 * 0.8), rel=1e-12)


def test_presets_carry_the_paper_values() -> None:
    e = GripForceReleaseConfig.experiment()
    h = GripForceReleaseConfig.human()
    assert (e.f_zlg_n, e.epsilon_for(4.0)) == (2.0, -0.4)
    assert h.f_zlg_n == 2.3
    assert h.epsilon_for(10.0) == pytest.approx(-0.236)


def test_grip_follows_eq1_line_from_fl0_fg0_to_fzlg() -> None:
    c = controller()
    f_g0 = c.f_g0_n
    w = MASS * G
    # Quasi-static: hold each load long enough for the 30 Hz filter to settle.
    for frac in (1.0, 0.75, 0.5, 0.25, 0.0):
        for k in range(100):
            cmd = c.step(inputs(0.002 * k, frac * w))
        expected = 2.0 + (f_g0 - 2.0) / w * (frac * w)
        assert cmd.force_limit_n == pytest.approx(expected, abs=0.02)
        assert not cmd.released
    # Between 0 and epsilon the zero-load grip holds.
    for k in range(100):
        cmd = c.step(inputs(1 + 0.002 * k, -0.3))
    assert cmd.force_limit_n == pytest.approx(2.0, abs=1e-6) and not cmd.released


def test_releases_below_epsilon_and_stays_open() -> None:
    c = controller()
    t = 0.0
    cmd = None
    for k in range(300):
        t = 0.002 * k
        load = MASS * G * (1 - k / 200) if k < 200 else -0.6  # the receiver takes the load, then pulls
        cmd = c.step(inputs(t, load))
        if cmd.released:
            break
    assert cmd is not None and cmd.released and cmd.close == 0.0
    assert c.load_n < -0.4
    assert c.step(inputs(t + 0.002, MASS * G)).released  # does not close again


def test_epsilon_nonnegative_is_refused_with_the_range() -> None:
    with pytest.raises(ValueError, match=r"epsilon_n=0.0 must be < 0 N"):
        GripForceReleaseConfig(epsilon_n=0.0)
    with pytest.raises(ValueError, match="epsilon_n=0.2"):
        GripForceReleaseConfig(epsilon_n=0.2)
    with pytest.raises(ValueError, match="epsilon_fraction_of_weight"):
        GripForceReleaseConfig(epsilon_fraction_of_weight=-0.02)
    with pytest.raises(ValueError, match="f_zlg_n"):
        GripForceReleaseConfig(f_zlg_n=0.0)
    with pytest.raises(ValueError, match="safety_factor"):
        GripForceReleaseConfig(safety_factor=0.5)


@pytest.mark.parametrize("bad", [float("nan"), 400.0])
def test_bad_load_signal_holds_the_grip_and_reports(bad: float) -> None:
    c = controller()
    for k in range(50):
        c.step(inputs(0.002 * k, MASS * G))
    grip_before = c.grip_n
    cmd = c.step(inputs(0.1, bad))  # NaN, or a reading beyond the 300 N range
    assert not cmd.released and cmd.close == 1.0
    assert cmd.force_limit_n == pytest.approx(grip_before)
    assert cmd.fault is not None and ("not finite" in cmd.fault or "saturated" in cmd.fault)
    # The fault latches: a pull afterwards does not release either.
    cmd = c.step(inputs(0.102, -5.0))
    assert not cmd.released and cmd.fault is not None


def bumped(load_n, accel_mps2: float = 0.0, steps: int = 200, **kw) -> tuple[bool, GripForceRelease]:
    """Hold the object for 0.2 s, then feed ``load_n(k)`` [N] (k = 0.. steps-1, 2 ms ticks),
    with ``accel_mps2`` [m/s^2] up while the load is below zero; True once released."""
    c = controller(**kw)
    for k in range(100):
        c.step(inputs(0.002 * k, MASS * G))
    released = False
    for k in range(steps):
        f = load_n(k)
        released |= c.step(inputs(0.2 + 0.002 * k, f, accel=(0, 0, accel_mps2 if f < 0 else 0.0))).released
    return released, c


def knock(k: int) -> float:
    """The load under a 20 ms knock: kicked to -3 N, then back to the weight."""
    return -3.0 if k < 10 else MASS * G


def test_acceleration_guard_holds_through_a_bump() -> None:
    # A bump: 20 ms of a 15 m/s^2 jolt with the load signal kicked to -3 N.
    assert bumped(knock, 15.0, accel_guard=False, load_rate_guard=False)[0]  # no guard: lets go on it
    assert not bumped(knock, 15.0, load_rate_guard=False)[0]


def test_load_rate_guard_holds_through_a_knock_the_arm_does_not_feel() -> None:
    # A stiff arm: the knock moves the load, not the hand (no acceleration).
    assert bumped(knock, accel_guard=False, load_rate_guard=False)[0]
    released, c = bumped(knock)
    assert not released
    # The knock is held with the grip it had: f_G0, not the zero-load grip of a taken load.
    assert c.grip_n == pytest.approx(c.f_g0_n, abs=0.05)


def test_a_light_tool_knocked_below_epsilon_before_its_rate_shows_is_held() -> None:
    # A 1 N tool knocked to -0.5 N for 30 ms: a 1.5 N fall (~75 N/s over the rate's 20 ms
    # window, below the 100 N/s floor) reaches epsilon within fast_fall_s.
    def run(**kw) -> bool:
        c = GripForceRelease(GripForceReleaseConfig.experiment(**kw), WristForceLoadEstimator(), ForceGripActuator())
        mass = 1.0 / G
        c.reset(mass, 0.0)
        released = False
        for k in range(300):
            f = -0.5 if 100 <= k < 115 else 1.0
            w = Wrench(t=0.002 * k, force=np.array([0.0, 0.0, -(GRIPPER_WEIGHT + f)]), torque=np.zeros(3))
            tare = Wrench(t=0.0, force=np.array([0.0, 0.0, -(GRIPPER_WEIGHT + 1.0)]), torque=np.zeros(3))
            inp = inputs(0.002 * k, f)
            released |= c.step(ReleaseInputs(inp.t, w, tare, inp.joint, inp.gripper, True, np.zeros(3))).released
        return released

    assert run(accel_guard=False, load_rate_guard=False)
    assert not run(accel_guard=False)


def test_a_receiver_who_snatches_is_let_go_once_the_pull_lasts() -> None:
    # The load falls as fast as under the knock but stays below epsilon: released once the
    # pull has lasted pull_confirm_s (0.08 s) after the load reached it.
    cfg = GripForceReleaseConfig.experiment()
    released, c = bumped(lambda k: -3.0)
    assert released
    assert 0.2 + cfg.pull_confirm_s <= c.t_release <= 0.2 + cfg.pull_confirm_s + 0.03


def test_a_human_take_is_released_at_once_with_the_rate_guard() -> None:
    # A minimum-jerk take of the weight over 0.4 s and a slight pull: the same release time
    # with and without the rate guard.
    w = MASS * G

    def take(k: int) -> float:
        s = min(0.002 * k / 0.4, 1.0)
        return w * (1.0 - (10 * s**3 - 15 * s**4 + 6 * s**5)) - 2.0 * max(0.0, 0.002 * k - 0.4)

    released, c = bumped(take, steps=400)
    released_off, c_off = bumped(take, steps=400, load_rate_guard=False)
    assert released and released_off and c.t_release == pytest.approx(c_off.t_release, abs=1e-9)


def test_load_rate_limit_scales_with_the_weight_above_its_floor() -> None:
    cfg = GripForceReleaseConfig.human()
    assert cfg.load_rate_limit_for(1.0) == cfg.load_rate_floor_n_s
    assert cfg.load_rate_limit_for(10.0) == pytest.approx(cfg.load_rate_weights_per_s * 10.0)
    with pytest.raises(ValueError, match="load_rate_weights_per_s"):
        GripForceReleaseConfig(load_rate_weights_per_s=0.0)
    with pytest.raises(ValueError, match="pull_confirm_s"):
        GripForceReleaseConfig(pull_confirm_s=-0.1)


def test_compliant_actuator_maps_force_to_travel_eq6() -> None:
    model = CompliantGripModel(theta_contact_m=0.030, theta_o_m=0.0325, f_g0_n=5.0, theta_offset_m=0.0004,
                               dtheta_grasp_m=0.0025)
    act = CompliantGripActuator(CompliantGripConfig(), model)
    act.reset(5.0)
    # eq 6 at f_G0 gives theta_o; at 0 gives theta_zgf = theta_contact - offset (eq 7)
    assert act.command(5.0)[0] * 0.035 == pytest.approx(0.0325)
    assert act.command(0.0)[0] * 0.035 == pytest.approx(0.0296)
    with pytest.raises(ValueError, match="grasp again"):
        act.reset(7.0)


def test_timer_releases_one_second_after_reach() -> None:
    p = TimerRelease(ForceGripActuator())
    p.reset(MASS, 0.0)
    assert not p.step(inputs(0.0, MASS * G, near_goal=False)).released
    assert not p.step(inputs(0.5, MASS * G)).released
    assert not p.step(inputs(1.49, MASS * G)).released
    assert p.step(inputs(1.5, MASS * G)).released


def test_displacement_releases_past_1cm() -> None:
    p = DisplacementRelease(ForceGripActuator(), fk=lambda q: np.array([q[0], 0.0, 0.0]))
    p.reset(MASS, 0.0)
    assert not p.step(inputs(0.0, MASS * G, q=[0.5, 0, 0, 0, 0, 0])).released
    assert not p.step(inputs(0.1, MASS * G, q=[0.509, 0, 0, 0, 0, 0])).released
    assert p.step(inputs(0.2, MASS * G, q=[0.5105, 0, 0, 0, 0, 0])).released


def test_threshold_needs_near_goal() -> None:
    p = ForceThresholdRelease(ForceGripActuator())
    p.reset(MASS, 0.0)
    assert not p.step(inputs(0.0, MASS * G - 3.5, near_goal=False)).released  # inertia during transport
    assert p.step(inputs(0.1, MASS * G - 3.5, near_goal=True)).released


def _with_side_force(inp: ReleaseInputs, side_n: float) -> ReleaseInputs:
    """``inp`` with ``side_n`` [N] more on the flange along world +y (a sideways pull)."""
    from dataclasses import replace as _replace

    f = np.asarray(inp.wrench.force, float) + np.array([0.0, side_n, 0.0])
    return _replace(inp, wrench=_replace(inp.wrench, force=f))


def _take_then_pull(c: GripForceRelease, side_n: float, carried_load_n: float) -> bool:
    """The receiver takes the load down to ``carried_load_n`` left on the robot over 0.5 s, then pulls sideways."""
    t, W = 0.0, MASS * G
    for k in range(250):
        t = k * 0.002
        load = W + (carried_load_n - W) * min(1.0, k / 200)
        if c.step(inputs(t, load)).released:
            return True
    for k in range(1, 150):  # the sideways pull rises to side_n over 0.1 s, then holds
        if c.step(_with_side_force(inputs(t + k * 0.002, carried_load_n), side_n * min(1.0, k / 50))).released:
            return True
    return False


def test_a_receiver_carrying_the_weight_who_pulls_sideways_is_let_go() -> None:
    # 003's rule alone waits for a pull along gravity: the sideways pull of a receiver who
    # draws the tool toward the body is not one (the grip had held a ladle against 300 N).
    c = controller()
    assert _take_then_pull(c, side_n=3.0, carried_load_n=0.0) and c.released_by == "pull in any direction"
    assert not _take_then_pull(controller(pull_any_direction=False), side_n=3.0, carried_load_n=0.0)
    assert controller().released_by == ""


def test_a_sideways_force_before_the_receiver_carries_the_weight_does_not_let_go() -> None:
    # Half the weight still on the robot: a sideways push is no take.
    assert not _take_then_pull(controller(), side_n=3.0, carried_load_n=0.5 * MASS * G)
    # Carried, but the force's change is below max(1 N, 25 % of the 4 N weight).
    assert not _take_then_pull(controller(), side_n=0.8, carried_load_n=0.0)


def test_lets_go_once_the_tool_has_left_the_gripper() -> None:
    """The receiver drew the tool out between the loosened pads: the load reads 0 (never
    003's pull) and the pads close on nothing. Once they are 4 mm inside the width they held
    the tool at, with the load gone, the controller lets go ("gripper empty"); pads that
    close as far with the weight still on them (a reading that contradicts the load) or only
    2.5 mm do not let go, nor does the rule when switched off."""
    def run(openings, load_n, **kw):
        c = controller(**kw)
        cmd = None
        for k, w in enumerate(openings):
            cmd = c.step(inputs(0.002 * k, load_n, opening_m=w))
            if cmd.released:
                return c, k
        return c, None

    closing = [0.030] * 100 + list(np.linspace(0.030, 0.020, 500))
    c, k = run(closing, 0.0)
    assert k is not None and c.released_by == "gripper empty"
    assert closing[k] < 0.026 and closing[k - 1] >= 0.026 - 1e-4  # at 4 mm past 30 mm
    assert run(closing, MASS * G)[1] is None  # the weight still on the pads
    assert run([0.030] * 100 + [0.0275] * 400, 0.0)[1] is None  # 2.5 mm: still holding
    assert run(closing, 0.0, empty_gripper=False)[1] is None


def test_empty_gripper_settings_are_checked() -> None:
    with pytest.raises(ValueError, match="empty_closing_m"):
        GripForceReleaseConfig(empty_closing_m=0.0)
    with pytest.raises(ValueError, match="empty_load_share"):
        GripForceReleaseConfig(empty_load_share=0.7)


def test_a_load_coming_back_fast_tightens_the_grip_at_once() -> None:
    """A receiver who has taken most of the weight and lets go: the load returns to the
    robot within 10 ms, a change as fast as a knock's. The rate guard keeps a falling load
    from loosening the grip; a rising one must tighten it at once, up eq 1's line, or the
    tool slips out of the loosened pads (population seeds 6 and 13: the tool slipped while
    the grip was held at the taken load's level for the guard's 0.25 s)."""
    w = MASS * G
    c = controller()

    def load(k: int) -> float:  # the take down to 10 % over 0.5 s, then let go at 0.6 s
        t = 0.002 * k
        return w * (1.0 - 0.9 * min(t / 0.5, 1.0)) if t < 0.6 else w * min(0.1 + 0.9 * (t - 0.6) / 0.01, 1.0)

    grips, released = [], False
    for k in range(500):
        cmd = c.step(inputs(0.002 * k, load(k)))
        released |= cmd.released
        grips.append(cmd.force_limit_n)
    assert not released
    t_back = 0.6 + 0.01
    low = grips[int(0.59 / 0.002)]
    assert low < 0.7 * c.f_g0_n  # the grip had followed the take down
    # Within 40 ms of the load's return (the load filter's lag) the grip is back at f_G0,
    # and it stays there through the guard's hold.
    after = grips[int((t_back + 0.04) / 0.002):int((t_back + 0.3) / 0.002)]
    assert min(after) == pytest.approx(c.f_g0_n, rel=0.05)
