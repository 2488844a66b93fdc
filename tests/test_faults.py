"""Injected faults: the specs, each fault's effect on what the robot reads or commands
(a fake cell, exact values), and the whole system failing safe under two of them."""

from __future__ import annotations

import json
from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest

from robot_handover.errors import ConfigError
from robot_handover.eval.scenarios import default_config, run_scenario
from robot_handover.sim.faults import FAULT_KINDS, Fault, FaultyCell, parse_faults
from robot_handover.signals import GripperState, HandObservation, JointState, Wrench

DT = 0.002


class FakeCell:
    """Just what :class:`FaultyCell` reads: a clock, the robot's readings, two truths."""

    def __init__(self) -> None:
        self.t = 0.0
        self.events: list = []
        self.config = SimpleNamespace(scene=SimpleNamespace(table_height_m=0.75))
        self.z_tool = 0.76
        self.taking = False
        self.cmd = 0.0
        self.behaviour = None

    def time(self) -> float:
        return self.t

    def step(self) -> None:
        self.t += DT

    def truth_robot_holding(self) -> bool:
        return True

    def truth_T_world_tool(self):
        T = np.eye(4)
        T[2, 3] = self.z_tool
        return T

    def truth_receiver_taking(self) -> bool:
        return self.taking

    def joint_state(self) -> JointState:
        z = np.zeros(6)
        return JointState(self.t, np.full(6, self.t), z, z, z)

    def wrist_wrench(self) -> Wrench:
        return Wrench(self.t, np.array([1.0, -2.0, -11.3]), np.zeros(3))

    def gripper_state(self) -> GripperState:
        return GripperState(self.t, 0.02, self.cmd, 20.0, 20.0)

    def command_gripper(self, close: float, force_limit_n=None) -> None:
        self.cmd = close

    def receiver_hand(self) -> HandObservation:
        return HandObservation(self.t, np.full((21, 3), self.t), True)


def run_for(fc: FaultyCell, seconds: float) -> None:
    for _ in range(int(round(seconds / DT))):
        fc.step()


def test_specs_take_the_kinds_defaults_and_refuse_bad_ones():
    f = Fault.parse("hand-lost")
    k = FAULT_KINDS["hand-lost"]
    assert (f.trigger, f.delay_s, f.duration_s) == (k.trigger, k.delay_s, k.duration_s)
    assert Fault.parse("ft-dead@take+0.5:1.5") == Fault("ft-dead", "take", 0.5, 1.5, 0.0)
    assert len(parse_faults("hand-lost,gripper-stall")) == 2
    with pytest.raises(ConfigError, match="unknown fault 'banana'"):
        Fault.parse("banana")
    with pytest.raises(ConfigError, match="unknown trigger 'soon'"):
        Fault.parse("ft-dead@soon")
    with pytest.raises(ConfigError, match="is not 'kind"):
        Fault.parse("ft-dead@@")


def test_the_bias_drifts_from_its_trigger_on_and_the_world_logs_it():
    cell = FakeCell()
    fc = FaultyCell(cell, parse_faults(["ft-bias-drift@start+0.5"]))
    run_for(fc, 0.4)
    assert fc.wrist_wrench().force[2] == pytest.approx(-11.3)
    run_for(fc, 1.1)  # t = 1.5 s: 1.0 s of drift at 2 N/s
    assert fc.wrist_wrench().force[2] == pytest.approx(-11.3 - 2.0 * (cell.t - 0.5), abs=1e-9)
    assert any(e == "fault_ft-bias-drift_on" for _, e in cell.events)


def test_saturation_clips_and_a_dead_sensor_reads_zero():
    fc = FaultyCell(FakeCell(), parse_faults(["ft-saturation", "ft-dead@start+1.0"]))
    fc.step()
    assert np.allclose(fc.wrist_wrench().force, [1.0, -2.0, -11.0])
    run_for(fc, 1.0)
    assert np.all(fc.wrist_wrench().force == 0.0)


def test_the_hand_is_lost_only_inside_its_window_and_latency_gives_older_frames():
    cell = FakeCell()
    fc = FaultyCell(cell, parse_faults(["hand-lost@lift+0.2:0.3", "hand-latency@start+0.0"]))
    valid = []
    for _ in range(400):
        fc.step()
        valid.append(fc.receiver_hand().valid)
    # The tool rests 1 cm above the table (not lifted): the lift-triggered loss never starts;
    # the latency alone invalidates nothing once 0.25 s of frames exist.
    assert all(valid[130:])
    assert fc.receiver_hand().t == pytest.approx(cell.t - 0.25, abs=DT)
    cell2 = FakeCell()
    cell2.z_tool = 0.9  # lifted
    fc2 = FaultyCell(cell2, parse_faults(["hand-lost@lift+0.2:0.3"]))
    lost = []
    for _ in range(400):
        fc2.step()
        lost.append(not fc2.receiver_hand().valid)
    t = np.arange(1, 401) * DT
    assert np.all(np.array(lost)[(t > 0.21) & (t < 0.49)]) and not np.any(np.array(lost)[(t < 0.19) | (t > 0.51)])


def test_a_stalled_gripper_does_not_open_and_a_stale_joint_state_freezes():
    cell = FakeCell()
    cell.z_tool = 0.9
    fc = FaultyCell(cell, parse_faults(["gripper-stall@start", "joint-stale@lift+0.1:0.2"]))
    fc.command_gripper(1.0)
    fc.command_gripper(0.0)  # told to open
    assert cell.cmd == 1.0
    run_for(fc, 0.15)
    js = fc.joint_state()
    run_for(fc, 0.1)
    assert fc.joint_state().t == js.t < cell.t - 0.05
    run_for(fc, 0.2)
    assert fc.joint_state().t == pytest.approx(cell.t)


def test_a_stale_joint_state_stops_the_arm_with_the_tool_held():
    cfg = replace(default_config("demo"), perception="truth", faults=("joint-stale",))
    run = run_scenario(cfg, None, plots=False)
    assert run.result.failure == "robot_fault"
    assert run.result.trace["truth_robot_holds"][-1] == 1.0  # holding what it holds
    assert not run.record["metrics"].get("dropped")


def test_the_fault_study_reads_what_the_system_did(tmp_path):
    from robot_handover.eval.studies import fault_study as fs

    cfg = fs.FaultStudyConfig(faults=("gripper-stall",), tools=("screwdriver",), seeds=(0,))
    summary = fs.run_study(cfg, tmp_path)
    s = summary[0]
    # The gripper never opened: the arm stopped instead of retreating with the tool in its fingers.
    assert (s["held"], s["dropped"], s["released_unsafely"], s["contacts"]) == (1, 0, 0, 0) and s["safe"]
    assert s["failures"] == {"gripper_fault": 1}
    rows = [json.loads(x) for x in (tmp_path / "rows.jsonl").read_text().splitlines()]
    assert rows[0]["outcome"] == "held"
    assert (tmp_path / "faults.png").stat().st_size > 5000 and "gripper-stall" in (tmp_path / "table.md").read_text()
    # A rerun resumes: nothing left to run, the same summary.
    assert fs.run_study(cfg, tmp_path) == summary


def test_the_fault_study_runs_with_the_physical_person_and_refuses_an_unknown_hand(tmp_path):
    from robot_handover.errors import ConfigError
    from robot_handover.eval.studies import fault_study as fs

    with pytest.raises(ConfigError, match="proxy, physical"):
        fs.FaultStudyConfig(hand="robotic")
    pytest.importorskip("gymnasium_robotics", reason="the physical hand needs the 'person' extra")
    cfg = fs.FaultStudyConfig(faults=("gripper-stall",), tools=("screwdriver",), seeds=(0,), hand="physical")
    s = fs.run_study(cfg, tmp_path)[0]
    assert (s["held"], s["dropped"], s["released_unsafely"]) == (1, 0, 0)
    row = json.loads((tmp_path / "rows.jsonl").read_text().splitlines()[0])
    assert row["hand"] == "physical"


class _KnockCell(FakeCell):
    """A fake cell with the knock channel the push acts through."""

    def __init__(self) -> None:
        super().__init__()
        self._knock_force = np.zeros(3)

    def _knock_tick(self):
        self._knock_force = np.zeros(3)
        return self._knock_force


def test_a_push_is_a_half_sine_sideways_force_on_the_tool_reported_as_a_knock():
    cell = _KnockCell()
    cell.z_tool = 0.9  # lifted: the trigger fires at once
    fc = FaultyCell(cell, parse_faults(["push@lift+0.1:0.1"]), seed=3)
    forces = []
    for _ in range(int(round(0.3 / DT))):
        fc.step()
        forces.append(cell._knock_tick())
        assert np.allclose(cell._knock_force, forces[-1])
    F = np.array(forces)
    mag = np.linalg.norm(F, axis=1)
    assert mag.max() == pytest.approx(FAULT_KINDS["push"].magnitude, rel=0.01)
    assert np.allclose(F[:, 2], 0.0)  # sideways
    on = np.flatnonzero(mag > 0)
    assert (on[-1] - on[0] + 1) * DT == pytest.approx(0.1, abs=2 * DT)
    d = F[on] / mag[on, None]
    assert np.allclose(d, d[0])  # one direction, drawn per seed
    other = FaultyCell(_KnockCell(), parse_faults(["push"]), seed=4)
    assert not np.allclose(other._push_dir, fc._push_dir)


def test_a_push_during_the_carry_does_not_make_the_robot_drop_or_release():
    cfg = replace(default_config("demo"), perception="truth", faults=("push",))
    run = run_scenario(cfg, None, plots=False)
    m, tr = run.record["metrics"], run.result.trace
    pushed = np.flatnonzero(np.asarray(tr["truth_knock_force_n"]) > 0.0)
    assert pushed.size > 0  # the push came, while the robot carried the tool
    assert tr["phase"][pushed[0]] == tr["phase"][pushed[-1]] and tr["truth_robot_holds"][pushed[0]] == 1.0
    assert not m.get("dropped") and not m.get("released_on_bump")
    assert run.result.success or tr["truth_robot_holds"][-1] == 1.0


def test_a_withdrawing_receiver_opens_draws_back_off_the_handle_and_comes_back_the_same_way():
    from robot_handover.sim.faults import _WithdrawnReceiver

    p0, n, body, rest = np.array([0.3, 0.5, 1.0]), np.array([0.0, 0.0, -1.0]), np.array([0.5, 0.95, 1.2]), np.array([0.5, 0.72, 0.92])
    w = _WithdrawnReceiver(None, rest, 2.0, p0, n, body)
    L, o = w.LEG_S, w.OPEN_S
    assert np.allclose(w.target(2.0 + 0.5 * o), p0)  # the fingers open first, the palm stays
    away = w.target(2.0 + o + L)
    assert np.allclose(away, p0 - w.AWAY_M * n)  # off the handle, against the palm's normal (up here)
    back = w.target(2.0 + o + 2 * L)
    assert back[2] == pytest.approx(away[2]) and np.linalg.norm(back - away) == pytest.approx(w.BACK_M)
    u = (body - away)[:2] / np.linalg.norm((body - away)[:2])
    assert np.allclose((back - away)[:2] / w.BACK_M, u)  # horizontally toward the body
    assert np.allclose(w.target(10.0), rest)
    w.come_back(10.0, rest)
    assert not w.back(10.0 + L)
    assert np.allclose(w.target(10.0 + L), back) and np.allclose(w.target(10.0 + 2 * L), away)
    assert w.back(10.0 + 2 * L)


def test_a_withdrawing_receiver_goes_round_the_robot_it_sees():
    """The robot's gripper stands where the way back toward the body would pass (the palm
    centre would go through it): the hand takes the clearest other way (the drawn-back point
    itself lies 9-12 cm from that cloud, so no way keeps the full ``CLEAR_M``)."""
    from robot_handover.sim.faults import _WithdrawnReceiver

    p0, n, body, rest = np.array([0.3, 0.5, 1.0]), np.array([0.0, 0.0, -1.0]), np.array([0.5, 0.95, 1.2]), np.array([0.5, 0.72, 0.92])
    free = _WithdrawnReceiver(None, rest, 2.0, p0, n, body)
    rng = np.random.default_rng(0)
    G = free.p_back + rng.uniform(-0.03, 0.03, (200, 3))  # a gripper-sized cloud on that way
    w = _WithdrawnReceiver(None, rest, 2.0, p0, n, body, G)
    assert not np.allclose(w.vias[0], free.p_back)
    ts = np.linspace(2.0 + w.OPEN_S + w.LEG_S, 8.0, 600)  # from the drawn-back point to rest
    path = np.array([w.target(t) for t in ts])
    gap = np.linalg.norm(path[:, None, :] - G[None], axis=2).min()
    assert gap >= 0.08
    assert np.allclose(path[-1], rest)


def test_the_receiver_withdrawing_mid_take_never_meets_the_gripper():
    """Hammer, seed 4: the receiver lets go 0.15 s into the take and comes back 2 s later.
    Straight to rest and straight back, its hand had hit the pads at 815 N. Now no contact
    carries any force, nothing drops, the robot lets go only once the receiver holds, and
    the receiver ends with the tool."""
    cfg = replace(default_config("demo"), tool="hammer", seed=4, faults=("withdraw",))
    cfg = replace(cfg, episode=replace(cfg.episode, compute_budget_s=(0.1, 0.5)))
    run = run_scenario(cfg, None, plots=False)
    m, tr = run.result.metrics, run.result.trace
    assert m["robot_receiver_contacts"] == 0 and m.get("robot_receiver_contact_peak_n", 0.0) == 0.0
    assert not m.get("dropped") and not m.get("released_before_holding")
    assert tr["truth_receiver_holds"][-1] == 1.0 and tr["truth_robot_holds"][-1] == 0.0


def test_the_gripper_slows_for_a_hand_it_comes_near_when_frames_drop_out():
    """Hammer seed 6 with half the tracker's frames missing: the goal moved to the held-out
    hand is checked against the palm as seen then; the hand then rises 2.5 cm toward the
    handle, and the gap between the robot's own parts and the seen hand is in the speed
    rule: the hand takes the hammer and nothing touches it.

    With the wrist's old reading (MuJoCo's sensor from the explicit acceleration) the same
    episode without the gap rule met the palm at 0.5 m/s (over 400 N). With the wrist read
    from the integrated motion the carry differs, and without the rule hammer seeds 0-15
    with dropouts no longer touched the hand, so the rule's effect is checked on its own
    terms (tests/test_speed_separation.py), not by that episode."""
    cfg = replace(default_config("demo"), tool="hammer", seed=6, faults=("hand-dropout",))
    cfg = replace(cfg, episode=replace(cfg.episode, compute_budget_s=(0.1, 0.5)))
    res = run_scenario(cfg, plots=False).result
    assert res.success, (res.failure, res.failure_detail)
    assert res.metrics["robot_receiver_contacts"] == 0
