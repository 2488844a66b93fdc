"""DMPTransport: convergence, safety under withdrawal, coupling never speeds up the motion
(002 §3.1.1), bad hand observations hold the robot, orientation and path constraints."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from robot_handover.control.dmp_forcing import learn_min_jerk_forcing
from robot_handover.control.dmp_transport import DMPTransport, DMPTransportConfig
from robot_handover.geometry import R_from_axis_angle, make_T
from robot_handover.signals import HandObservation
from robot_handover.sim.behaviours_perturbed import ReceiverSense, Withdrawal

DT = 0.002
FORCING = learn_min_jerk_forcing()
R0 = np.diag([1.0, -1.0, -1.0])  # gripper pointing down
T_START = make_T(R0, [0.49, 0.13, 0.34])
T_GOAL = make_T(R_from_axis_angle([0, 0, 1], math.pi / 4) @ R0, [0.45, 0.50, 0.40])
PALM0 = np.array([0.50, 0.80, 0.10])


def obs(t, p, valid=True):
    return HandObservation(t, np.broadcast_to(np.asarray(p, float), (21, 3)), valid)


def make(setting="NR", **kw) -> DMPTransport:
    tr = DMPTransport(DMPTransportConfig(setting=setting, **kw), forcing=FORCING)
    tr.reset(T_START, T_GOAL, 0.0)
    return tr


def run(tr, hand_fn, T_end, goal_fn=None):
    ts, ps, vs, infos, cmds = [], [], [], [], []
    for k in range(1, int(round(T_end / DT)) + 1):
        t = k * DT
        Tg = T_GOAL if goal_fn is None else goal_fn(t)
        c = tr.step(t, hand_fn(t), Tg)
        ts.append(t)
        ps.append(c.T_world_tcp_desired[:3, 3].copy())
        vs.append(c.v_world_tcp_desired.copy())
        infos.append(c.info)
        cmds.append(c)
    return np.array(ts), np.array(ps), np.array(vs), infos, cmds


def test_nr_reaches_goal_in_about_1_3_s():
    tr = make("NR")
    t, p, v, _, cmds = run(tr, lambda t: obs(t, PALM0), 2.5)
    g = T_GOAL[:3, 3]
    done = np.array([c.done for c in cmds])
    assert np.linalg.norm(p[-1] - g) < 0.01
    t_done = t[np.argmax(done)]
    assert abs(t_done - 1.3) <= 0.15, t_done
    # orientation arrived too
    R_end = cmds[-1].T_world_tcp_desired[:3, :3]
    assert np.allclose(R_end, T_GOAL[:3, :3], atol=1e-6)


@pytest.mark.parametrize("setting", ["R1", "R2"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_withdrawal_stops_the_robot_and_it_does_not_reach_g(setting, seed):
    rng = np.random.default_rng(seed)
    beh = Withdrawal()
    tr = make(setting)
    g_hand = T_GOAL[:3, 3]
    beh.reset(rng, PALM0, g_hand, 0.0)
    palm = PALM0.copy()
    ts, ps, dists = [], [], []
    t = 0.0
    while t < beh.t_back:
        t += DT
        c = tr.step(t, obs(t, palm), T_GOAL)
        p = c.T_world_tcp_desired[:3, 3].copy()
        palm = beh.command(t, ReceiverSense(t, palm, p, True, False)).p_world_palm_target
        ts.append(t)
        ps.append(p)
        dists.append(c.info["goal_distance_m"])
    ts, ps, dists = np.array(ts), np.array(ps), np.array(dists)
    toward = -np.gradient(dists, ts)
    # Within 0.5 s of the start of the withdrawal the speed toward g is below 0.05 m/s, and it
    # stays below while the hand retreats.
    retreat = (ts >= beh.t_withdraw + 0.5) & (ts <= beh.t_away)
    assert retreat.any()
    assert np.max(toward[retreat]) < 0.05, np.max(toward[retreat])
    # The robot does not reach the handover position while the hand is away (the paper's
    # coupling slows it but does not stop it: it creeps on, see the study report).
    assert np.min(dists) > 0.05


def hand_paths():
    """Random hand motions: waypoints within reach of the handover position, random timing."""
    pt = st.tuples(st.floats(-0.3, 0.3), st.floats(-0.4, 0.4), st.floats(-0.3, 0.3))
    return st.lists(st.tuples(pt, st.floats(0.05, 0.8)), min_size=1, max_size=6)


@settings(max_examples=25, deadline=None)
@given(path=hand_paths(), setting=st.sampled_from(["R1", "R2"]))
def test_coupling_never_leads_the_uncoupled_motion(path, setting):
    g = T_GOAL[:3, 3]
    knots_t, knots_p = [0.0], [PALM0]
    for (dx, dy, dz), dur in path:
        knots_t.append(knots_t[-1] + dur)
        knots_p.append(g + np.array([dx, dy, dz]))
    knots_t, knots_p = np.array(knots_t), np.array(knots_p)

    def hand(t):
        p = np.array([np.interp(t, knots_t, knots_p[:, i]) for i in range(3)])
        return obs(t, p)

    T_end = 2.5
    _, p_nr, _, _, _ = run(make("NR"), hand, T_end)
    _, p_c, _, _, _ = run(make(setting), hand, T_end)
    x0 = T_START[:3, 3]
    u = (g - x0) / np.linalg.norm(g - x0)
    lead = (p_c - x0) @ u - (p_nr - x0) @ u
    assert lead.max() < 1e-6, lead.max()


def _hold_check(bad_obs_fn):
    """Valid hand for 0.5 s, then the bad observations: after the timeout the commanded
    pose must not move any more and the commanded velocity must be zero."""
    tr = make("R2")
    cfg = tr.config
    t_bad = 0.5

    def hand(t):
        return obs(t, PALM0) if t <= t_bad else bad_obs_fn(t)

    t, p, v, infos, _ = run(tr, hand, 1.5)
    after = t > t_bad + cfg.hand_timeout_s + DT
    assert np.all([i["hold"] == 1.0 for i, a in zip(infos, after) if a])
    assert np.max(np.linalg.norm(p[after] - p[after][0], axis=1)) == 0.0
    assert np.all(v[after] == 0.0)
    # It was moving before and keeps moving until the timeout (zero-order hold of the data).
    before = (t > 0.3) & (t < t_bad + cfg.hand_timeout_s - DT)
    assert np.all(np.linalg.norm(v[before], axis=1) > 0.0)
    return tr


def test_nan_hand_observations_hold_the_robot():
    nan = np.full((21, 3), np.nan)
    _hold_check(lambda t: HandObservation(t, nan, True))


def test_missing_hand_observations_hold_the_robot():
    _hold_check(lambda t: None)


def test_invalid_hand_observations_hold_the_robot():
    _hold_check(lambda t: obs(t, PALM0, valid=False))


def test_stale_hand_observations_hold_the_robot():
    _hold_check(lambda t: obs(0.5, PALM0))  # the tracker keeps sending the same old frame


def test_future_stamped_and_jumping_observations_are_ignored():
    tr = make("R2")
    c = tr.step(0.002, obs(0.002, PALM0), T_GOAL)
    c = tr.step(0.004, obs(0.5, PALM0), T_GOAL)  # time stamp in the future
    c = tr.step(0.006, obs(0.006, PALM0 + np.array([0.0, -0.5, 0.0])), T_GOAL)  # 0.5 m in 4 ms
    assert c.info["hand_rejected"] == 2.0
    assert c.info["hand_distance_m"] == pytest.approx(np.linalg.norm(T_GOAL[:3, 3] - PALM0))


def test_no_observation_yet_holds_at_start():
    tr = make("NR")
    _, p, v, infos, _ = run(tr, lambda t: None, 0.5)
    assert np.allclose(p, T_START[:3, 3]) and np.all(v == 0.0)
    assert all(i["hold"] == 1.0 for i in infos)


def test_resumes_after_data_return_and_converges():
    tr = make("NR")
    hand = lambda t: None if 0.4 < t < 0.9 else obs(t, PALM0)  # noqa: E731
    t, p, v, infos, cmds = run(tr, hand, 3.5)
    assert np.linalg.norm(p[-1] - T_GOAL[:3, 3]) < 0.01 and cmds[-1].done
    assert np.max(np.linalg.norm(np.diff(v, axis=0), axis=1)) < 0.5  # no velocity jump on resume


def test_online_goal_update_reaches_the_new_goal():
    g2 = T_GOAL.copy()
    g2[:3, 3] += [0.05, -0.04, 0.03]
    tr = make("NR")
    _, p, _, _, cmds = run(tr, lambda t: obs(t, PALM0), 3.0, goal_fn=lambda t: T_GOAL if t < 0.6 else g2)
    assert np.linalg.norm(p[-1] - g2[:3, 3]) < 0.01 and cmds[-1].done


def test_z_rotation_only_and_straight_line():
    tr = make("NR", z_rotation_only=True, straight_line=True)
    push = np.array([0.0, 0.0, 30.0])  # a vertical push: compliance would lift it off the line
    x0, g = T_START[:3, 3], T_GOAL[:3, 3]
    u = (g - x0) / np.linalg.norm(g - x0)
    for k in range(1, 1000):
        t = k * DT
        c = tr.step(t, obs(t, PALM0), T_GOAL, f_ext_world_n=push if 0.3 < t < 0.6 else None)
        R = c.T_world_tcp_desired[:3, :3]
        assert np.allclose(R[:, 2], R0[:, 2], atol=1e-9)  # z axis kept: rotation about world z only
        d = c.T_world_tcp_desired[:3, 3] - x0
        assert np.linalg.norm(d - (d @ u) * u) < 1e-9
    assert np.linalg.norm(c.T_world_tcp_desired[:3, 3] - g) < 0.01


def test_z_rotation_only_refuses_a_tilted_goal():
    tilted = make_T(R_from_axis_angle([1, 0, 0], 0.3) @ T_GOAL[:3, :3], T_GOAL[:3, 3])
    tr = DMPTransport(DMPTransportConfig(z_rotation_only=True), forcing=FORCING)
    with pytest.raises(ValueError, match="tilts"):
        tr.reset(T_START, tilted, 0.0)


def test_compliance_yields_to_a_push():
    g = T_GOAL[:3, 3]
    x0 = T_START[:3, 3]
    u = (g - x0) / np.linalg.norm(g - x0)
    free, pushed = make("NR"), make("NR")
    for k in range(1, 600):
        t = k * DT
        a = free.step(t, obs(t, PALM0), T_GOAL)
        b = pushed.step(t, obs(t, PALM0), T_GOAL, f_ext_world_n=-20.0 * u)
    lag = (a.T_world_tcp_desired[:3, 3] - b.T_world_tcp_desired[:3, 3]) @ u
    assert lag > 0.02


def test_config_out_of_range_is_refused():
    with pytest.raises(ValueError, match=r"hand_timeout_s = -1.0 is outside its valid range \(0.0, 2.0\]"):
        DMPTransportConfig(hand_timeout_s=-1.0)
    with pytest.raises(ValueError, match="unknown controller setting"):
        DMPTransport(DMPTransportConfig(setting="R9"), forcing=FORCING)


@pytest.mark.parametrize("share", [1.0, 0.6])
def test_orientation_never_leads_the_position_along_the_way(share):
    """With a receiver's hand far away, R2's spatial coupling damps the position while the
    phase runs on: the orientation still follows the position's share of the way (over
    ``orientation_share`` of it), so the carry keeps to the planned straight-line-and-slerp
    way, and arrives in the goal orientation."""
    from robot_handover.geometry import angle_between_rotations

    tr = make("R2", orientation_share=share)
    far = np.array([0.5, 1.6, 0.9])
    ts, ps, _, infos, cmds = run(tr, lambda t: obs(t, far), 8.0)
    way = float(np.linalg.norm(T_GOAL[:3, 3] - T_START[:3, 3]))
    tol = tr.config.done_tol_m
    covered = 1.0 - np.clip((np.linalg.norm(ps - T_GOAL[:3, 3], axis=1) - tol) / (way - tol), 0.0, 1.0)
    lam = np.array([i["orientation_progress"] for i in infos])
    assert np.all(lam <= np.minimum(covered / share, 1.0) + 1e-9)
    assert np.all(np.diff(lam) >= -1e-12)
    k = int(np.argmax(covered > 0.5))  # half way: the turn is half done (share 1) or more
    assert lam[k] >= min(0.5 / share, 1.0) - 0.05
    assert 0.3 < covered[-1] < 1.0  # damped: part of the way in 8 s
    tr_near = make("R2", orientation_share=share)  # a hand waiting at the handover point: it arrives
    _, _, _, _, cmds = run(tr_near, lambda t: obs(t, T_GOAL[:3, 3]), 6.0)
    assert cmds[-1].done
    assert angle_between_rotations(cmds[-1].T_world_tcp_desired[:3, :3], T_GOAL[:3, :3]) < 1e-3


@pytest.mark.parametrize("setting", ["R1", "R2"])
def test_coupling_grace_runs_uncoupled_then_the_coupling_takes_over(setting):
    """With ``coupling_grace_s`` the carry moves as NR for the grace (a receiver who just
    asked is still at rest), and afterwards a hand that never comes slows it as without
    the grace: the coupled carry ends behind the NR one."""
    still = lambda t: obs(t, PALM0)  # noqa: E731
    grace = 0.4
    _, p_nr, _, _, _ = run(make("NR"), still, 2.0)
    _, p_g, _, info_g, _ = run(make(setting, coupling_grace_s=grace), still, 2.0)
    _, p_c, _, _, _ = run(make(setting), still, 2.0)
    k = int(round(grace / DT)) - 1
    assert np.allclose(p_g[:k], p_nr[:k], atol=1e-9)
    x0, g = T_START[:3, 3], T_GOAL[:3, 3]
    u = (g - x0) / np.linalg.norm(g - x0)
    assert (p_g[k] - x0) @ u > (p_c[k] - x0) @ u + 0.02  # the grace did not slow the start
    assert info_g[k + 10]["C_t"] > 1.0  # a still hand: the coupling is on after the grace
    assert (p_g[-1] - x0) @ u < (p_nr[-1] - x0) @ u - 0.005  # and slows the rest of the carry


def test_coupling_grace_keeps_the_hold_on_a_lost_hand():
    tr = make("R2", coupling_grace_s=1.0)
    _, p, v, _, _ = run(tr, lambda t: obs(t, PALM0, valid=t < 0.2), 0.6)
    assert np.linalg.norm(v[-1]) == 0.0
    assert np.linalg.norm(p[-1] - p[int(0.35 / DT)]) < 1e-12


@pytest.mark.parametrize("setting", ["R1", "R2"])
def test_coupling_onset_brings_the_coupling_in_without_a_speed_jump(setting):
    """With ``coupling_onset_s`` after a grace, the coupling's weight rises linearly from 0 to
    1 (tau from tau0 to tau0 (1 + C_t)): the DMP's speed falls at under 40 % of the rate of
    the coupling switched on at once (8-10 m/s^2 here, four times the 2.5 m/s^2 the carry's
    follower can follow); once the weight is 1, tau is the coupling's own."""
    still = lambda t: obs(t, PALM0)  # noqa: E731
    grace, onset = 0.4, 0.3
    _, _, v_step, info_step, _ = run(make(setting, coupling_grace_s=grace), still, 1.2)
    _, _, v_ramp, info_ramp, _ = run(make(setting, coupling_grace_s=grace, coupling_onset_s=onset), still, 1.2)
    speed_step, speed_ramp = np.linalg.norm(v_step, axis=1), np.linalg.norm(v_ramp, axis=1)
    k = int(round(grace / DT))
    decel_step = -np.diff(speed_step[k - 5:k + 5]).min() / DT
    decel_ramp = -np.diff(speed_ramp[k - 5:k + int(onset / DT) + 5]).min() / DT
    assert decel_step > 7.0  # the switch: the speed falls by a third within ~0.05 s
    assert decel_ramp < 0.4 * decel_step
    weights = [i["coupling_weight"] for i in info_ramp]
    assert weights[k - 2] == 0.0 and weights[-1] == 1.0
    mid = k + int(round(0.5 * onset / DT))
    assert abs(weights[mid] - 0.5) < 0.02
    assert abs(info_ramp[-1]["tau"] - (1.0 + info_ramp[-1]["C_t"])) < 1e-9  # tau0 = 1


def test_coupling_onset_out_of_range_is_refused():
    with pytest.raises(ValueError, match="coupling_onset_s"):
        DMPTransportConfig(coupling_onset_s=-0.1)
