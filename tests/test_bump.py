"""The bump metric and the injected knock: a bump is the held tool hitting something (or
being knocked), not the receiver's take; the release must not let go on one."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from robot_handover.episode.runner import EpisodeResult
from robot_handover.eval.scenarios import _transfer_metrics, default_config, run_scenario, tool_accel_m_s2
from robot_handover.sim.knock import Knock, KnockConfig, direction_in_cone

DT = 0.002
W = 4.8  # N, about the hammer's weight


# ----------------------------------------------------------------------------- the metric


def synthetic_take(bump_at_s: float | None = None, release_s: float = 1.0) -> EpisodeResult:
    """A trace of a take: the receiver's load rises to the weight over 0.5 s, and the tool
    is jerked up at 6 m/s^2 just before the release (a heavy tool's take), with the bump
    channel set for 20 ms from ``bump_at_s`` (or never)."""
    t = np.arange(0.0, 1.6, DT)
    s = np.clip((t - 0.4) / 0.5, 0.0, 1.0)
    load = W * (10 * s**3 - 15 * s**4 + 6 * s**5)
    a = np.where((t > release_s - 0.05) & (t < release_s + 0.05), 6.0, 0.0)  # m/s^2, up
    z = 1.0 + np.cumsum(np.cumsum(a) * DT) * DT
    bump = np.zeros(t.size)
    if bump_at_s is not None:
        bump[(t >= bump_at_s) & (t < bump_at_s + 0.02)] = 1.0
    trace = {"t": t, "tool_pos": np.column_stack([np.full(t.size, 0.4), np.full(t.size, 0.6), z]),
             "truth_receiver_load_z_n": load, "truth_receiver_holds": (t > release_s).astype(float),
             "truth_tool_bump": bump}
    return EpisodeResult(True, None, "", {"release_time_s": release_s}, [], [], trace, {}, {})


def test_a_take_that_jerks_the_tool_is_no_bump() -> None:
    res = synthetic_take()
    m = _transfer_metrics(res, W)
    assert m["tool_accel_peak_before_release_m_s2"] > 3.0  # what the acceleration flag fired on
    assert m["released_on_bump"] is False


@pytest.mark.parametrize("bump_at_s, expected", [(0.85, True), (0.98, True), (0.6, False), (1.2, False)])
def test_a_release_within_the_window_after_a_bump_is_flagged(bump_at_s: float, expected: bool) -> None:
    # The window is 0.3 s before the release (TransferMetricsConfig.bump_window_s).
    assert _transfer_metrics(synthetic_take(bump_at_s), W)["released_on_bump"] is expected


def test_tool_acceleration_of_a_parabola() -> None:
    t = np.arange(0.0, 1.0, DT)
    p = np.column_stack([0.5 * 2.0 * t**2, np.zeros(t.size), np.zeros(t.size)])
    a = tool_accel_m_s2(t, p)
    assert np.allclose(a[50:-50], 2.0, atol=1e-6)


# ----------------------------------------------------------------------------- the knock


def test_knock_config_names_the_bad_value() -> None:
    with pytest.raises(ValueError, match="peak_force_n"):
        KnockConfig(peak_force_n=-1.0)
    with pytest.raises(ValueError, match="delay_s"):
        KnockConfig(delay_s=(0.5, 0.2))
    with pytest.raises(ValueError, match="direction"):
        KnockConfig(direction=(0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="peak_force_n > 0"):
        Knock(KnockConfig(), seed=0)


def test_knock_draws_are_seeded_and_in_the_cone() -> None:
    cfg = KnockConfig(peak_force_n=20.0, spread_deg=30.0)
    a, b, c = Knock(cfg, 3), Knock(cfg, 3), Knock(cfg, 4)
    assert a.delay_s == b.delay_s and np.array_equal(a.direction, b.direction)
    assert a.delay_s != c.delay_s
    rng = np.random.default_rng(0)
    ups = np.array([direction_in_cone(np.array([0.0, 0.0, 2.0]), math.radians(30.0), rng) for _ in range(500)])
    assert np.allclose(np.linalg.norm(ups, axis=1), 1.0)
    assert ups[:, 2].min() >= math.cos(math.radians(30.0)) - 1e-9


def test_knock_is_one_half_sine_of_its_impulse() -> None:
    cfg = KnockConfig(peak_force_n=20.0, duration_s=0.05, delay_s=(0.1, 0.1), spread_deg=0.0)
    k = Knock(cfg, 0)
    k.at_rest(1.0)
    k.at_rest(2.0)  # only the first call arms it
    assert k.t_start == pytest.approx(1.1)
    forces = []
    for t in np.arange(1.0, 1.3, DT):
        if k.due(t):
            k.start(robot_holds=True)
        forces.append(k.force_world_n(t))
    f = np.array(forces)
    assert np.allclose(f[:, :2], 0.0) and f[:, 2].max() == pytest.approx(20.0, abs=0.1)
    assert f[:, 2].sum() * DT == pytest.approx(cfg.impulse_n_s, rel=0.03)
    assert k.state == "done"


def test_knock_is_skipped_when_the_robot_no_longer_holds() -> None:
    k = Knock(KnockConfig(peak_force_n=20.0, delay_s=(0.0, 0.0)), 0)
    k.at_rest(0.0)
    assert k.due(0.0)
    k.start(robot_holds=False)
    assert k.state == "skipped" and not k.force_world_n(0.01).any()


def test_the_knock_reaches_the_tool_in_the_cell() -> None:
    """The tool floating (gravity off) gets the knock's impulse as momentum: m dv = 2 F T / pi."""
    import mujoco

    from robot_handover.sim.cell import CellConfig, SimCell
    from robot_handover.tools import get_tool

    knock = KnockConfig(peak_force_n=20.0, duration_s=0.05, delay_s=(0.0, 0.0), direction=(1.0, 0.0, 0.0),
                        spread_deg=0.0)
    cell = SimCell(get_tool("hammer"), CellConfig(knock=knock, depth_noise=False), seed=0)
    m, d = cell.model, cell.data
    adr = m.jnt_qposadr[m.joint("tool_free").id]
    dof = m.jnt_dofadr[m.joint("tool_free").id]
    d.qpos[adr + 2] += 0.5  # lifted off the table, nothing touches it
    d.qvel[dof:dof + 6] = 0.0
    m.opt.gravity[:] = 0.0
    mujoco.mj_forward(m, d)
    cell.truth_robot_holding = lambda: True  # the knock is for a held tool
    cell.knock.at_rest(cell.time())
    impulse = 0.0
    for _ in range(40):
        cell.step()
        impulse += cell.truth_knock_force_n()[0] * cell.control_dt
    assert impulse == pytest.approx(knock.impulse_n_s, rel=0.03)
    assert d.qvel[dof] * cell.tool.mass_kg == pytest.approx(impulse, rel=0.02)
    assert ("knock_start" in [e for _, e in cell.events])


def test_the_bump_scenario_round_trips_through_its_record() -> None:
    import json

    from robot_handover.eval.scenarios import ScenarioConfig, config_from_dict, config_to_dict

    cfg = default_config("bump")
    assert cfg.cell.knock.enabled and cfg.receiver == "gesture-hesitates" and cfg.release == "grip-force-compliant"
    again = config_from_dict(ScenarioConfig, json.loads(json.dumps(config_to_dict(cfg))))
    assert again == cfg  # a replay knocks the same way


# ----------------------------------------------------------------------------- the contacts


def test_what_counts_as_an_obstacle_of_the_held_tool() -> None:
    from robot_handover.sim.cell import CellConfig, SimCell
    from robot_handover.sim.truth import SimMonitor
    from robot_handover.tools import get_tool

    cell = SimCell(get_tool("hammer"), CellConfig(depth_noise=False), seed=0)
    mon = SimMonitor(cell)
    m = cell.model
    tool = min(cell._tool_geoms)
    pad = int(cell._pad_geoms[0])
    table, palm = m.geom("table").id, m.geom("receiver/palm_geom").id
    torso = next(g for g in range(m.ngeom) if m.geom_bodyid[g] == m.body("receiver/torso").id)
    arm = next(g for g in mon._robot if g not in mon._gripper)
    for other, obstacle in ((table, True), (pad, False), (palm, False), (torso, True), (arm, True)):
        assert mon._obstacle(tool, other, True, False) is obstacle, m.geom(other).name or other
        assert mon._obstacle(other, tool, False, True) is obstacle
    assert mon._obstacle(pad, table, False, False)  # the gripper hits the table
    assert not mon._obstacle(pad, arm, False, False)  # the robot's own parts
    # The tool lying on the table is no bump: it was never lifted clear.
    for _ in range(5):
        cell.step()
        assert mon.sample()["tool_bump"] == 0.0


def test_bumps_count_once_the_tool_was_held_clear() -> None:
    from robot_handover.sim.cell import CellConfig, SimCell
    from robot_handover.sim.truth import CLEAR_S, SimMonitor
    from robot_handover.tools import get_tool

    cell = SimCell(get_tool("hammer"), CellConfig(depth_noise=False), seed=0)
    mon = SimMonitor(cell)
    seen = []
    n_clear = int(round(CLEAR_S / cell.control_dt))
    # Held, touching the table (the grasp), then held clear for a little less than CLEAR_S
    # (the pads' first touch lifts the tool for a few ticks), then clear long enough.
    pattern = [(True, True)] * 10 + [(True, False)] * (n_clear - 5) + [(True, True)] * 5 + [(True, False)] * (n_clear + 1)
    for holds, obstacle in pattern:
        cell.step()
        seen.append(mon._tool_bump(holds, obstacle, 0.0))
    assert not any(seen)
    cell.step()
    assert mon._tool_bump(True, True, 0.0)  # now a contact is a bump
    cell.step()
    assert mon._tool_bump(True, False, 5.0)  # and so is a knock


# ----------------------------------------------------------------------------- in the cell


def run_bump(tool: str, release: str, knock_n: float, seed: int, scenario: str = "bump",
             holding_hand_interlock: bool = True):
    cfg = replace(default_config(scenario), tool=tool, seed=seed, release=release)
    if scenario == "bump":
        cfg = replace(cfg, cell=replace(cfg.cell, knock=replace(cfg.cell.knock, peak_force_n=knock_n)))
    # A fixed compute charge: the episode does not depend on the machine's load.
    cfg = replace(cfg, episode=replace(cfg.episode, compute_budget_s=(0.1, 0.5),
                                       release_needs_holding_hand=holding_hand_interlock))
    return run_scenario(cfg, plots=False).result


def test_the_default_release_holds_through_a_knock_and_hands_over() -> None:
    res = run_bump("hammer", "grip-force-compliant", 20.0, seed=2)
    m, tr = res.metrics, res.trace
    assert m["knock_state"] == "done" and m["receiver_taking_at_knock"] is False
    t = tr["t"]
    knocked = tr["truth_knock_force_n"] > 0
    assert np.array_equal(knocked, (tr["truth_tool_bump"] > 0.5) & knocked)  # the channel sees it
    # The knock reached the tool through the robot's own sensor: the wrist force moved by
    # more than half the knock's peak.
    fz = tr["wrench_force"][:, 2]
    i0 = int(np.argmax(knocked))
    assert np.max(np.abs(fz[knocked] - fz[i0 - 1])) > 10.0
    assert res.success and not m["released_on_bump"] and not m["dropped"]
    assert m["release_time_s"] > m["knock_start_s"] + 0.5  # to the receiver, after the take
    assert float(t[np.argmax(tr["truth_receiver_taking"] > 0.5)]) > m["knock_start_s"]


def test_a_release_that_lets_go_on_the_knock_is_flagged() -> None:
    """003's acceleration guard alone, and no interlock on the receiver's fingers: the knock's
    load change reads as the pull, and the gripper opens to the open hand at the handle."""
    res = run_bump("hammer", "grip-force-compliant-accel-guard-only", 20.0, seed=2, holding_hand_interlock=False)
    m = res.metrics
    assert m["knock_state"] == "done"
    assert m["knock_start_s"] <= m["release_time_s"] <= m["knock_start_s"] + 0.05  # during the knock
    assert m["released_on_bump"] and m["dropped"] and not res.success


def test_the_holding_hand_interlock_keeps_the_tool_through_the_same_knock() -> None:
    """The same release and knock with the interlock (the default): the receiver's hand at the
    handle has not closed yet, so the knock's pull lets nothing go; it lets go after the take."""
    res = run_bump("hammer", "grip-force-compliant-accel-guard-only", 20.0, seed=2)
    m = res.metrics
    assert m["knock_state"] == "done"
    assert not m["released_on_bump"] and not m["dropped"]
    assert m["release_time_s"] > m["knock_start_s"] + 0.5


def test_a_normal_hammer_take_is_no_bump() -> None:
    """The receiver's own take of the hammer accelerates it past 003's 3 m/s^2 guard
    threshold; nothing hits it, so the release is not one on a bump."""
    res = run_bump("hammer", "grip-force-compliant", 0.0, seed=0, scenario="demo")
    m = res.metrics
    assert res.success and "knock_state" not in m
    assert not (res.trace["truth_tool_bump"] > 0.5).any()
    assert m["tool_accel_peak_before_release_m_s2"] > 3.0  # what the acceleration flag fired on
    assert m["released_on_bump"] is False


@pytest.mark.parametrize("delay_s", [0.0, 0.5])
def test_a_hesitating_receiver_rests_on_the_handle_before_it_closes(delay_s: float) -> None:
    from robot_handover.sim import receiver as rx

    b = rx.ReachGraspPull(rx.ReachGraspPullConfig(reaction_s=(0.0, 0.0), reach_s=(0.1, 0.1),
                                                  close_delay_s=(delay_s, delay_s)))
    p = np.array([0.4, 0.6, 1.0])
    b.reset(np.random.default_rng(0), p, p, 0.0)
    closed_at = None
    for t in np.arange(0.0, 1.0, DT):
        cmd = b.command(float(t), rx.ReceiverSense(float(t), p, p, True, False))
        if cmd.close_hand and closed_at is None:
            closed_at = float(t)
        assert np.allclose(cmd.p_world_palm_target, p)  # the hand stays on the handle
    assert closed_at == pytest.approx(0.1 + delay_s, abs=2 * DT)
