"""The whole chain's fault paths in the cell: the hand lost during the carry, a gesture never
made, a hand never shown, a tool never found. Each ends with its reason and the tool held
or left where it was; a lost hand holds the arm."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from robot_handover.eval import parts_registry as parts
from robot_handover.eval.scenarios import default_config, run_scenario
from robot_handover.perception.hand_backends import lost
from robot_handover.sim.cell import CellConfig


class _DarkDuringCarry:
    """The simulated tracker, blind for ``dark_s`` from ``window[0]`` (set by the test once
    the carry has begun): the hand is lost mid-carry."""

    def __init__(self, inner, dark_s: float) -> None:
        self.inner, self.dark_s = inner, dark_s
        self.window: tuple[float, float] | None = None

    def start(self, t: float) -> None:
        if self.window is None:
            self.window = (t, t + self.dark_s)

    def track(self, t, frame, truth):
        obs = self.inner.track(t, frame, truth)
        if self.window is not None and self.window[0] <= t < self.window[1]:
            return lost(obs.t)
        return obs


def test_the_carry_holds_while_the_hand_is_lost(monkeypatch) -> None:
    trackers: list[_DarkDuringCarry] = []

    def make(cfg):
        trackers.append(_DarkDuringCarry(parts._sim_hand(cfg), 0.6))
        return trackers[-1]

    def hook(ep) -> None:  # 0.3 s into the carry, the hand is lost for 0.6 s
        if ep.phase == "transport":
            trackers[0].start(ep.cell.time() + 0.3)

    monkeypatch.setitem(parts.HAND_TRACKERS, "dark-during-carry", make)
    cfg = replace(default_config("demo"), perception="truth", hand_tracker="dark-during-carry")
    run = run_scenario(cfg, None, plots=False, frame_hook=hook)
    w = trackers[0].window
    assert w is not None, "the carry never began"
    tr = run.result.trace
    t, ph = tr["t"], tr["phase"]
    # Once the DMP's 0.15 s staleness limit has passed and the follower has braked (at most
    # v^2 / 2a = 1^2 / 5 m at its 2.5 m/s^2), the commanded TCP stands still while blind.
    m = (t > w[0] + 0.15 + 0.4) & (t < w[1]) & (ph == 7)
    assert m.sum() > 20
    p = tr["tcp_target_pos"][m]
    assert np.max(np.linalg.norm(p - p[0], axis=1)) < 0.002
    # The hand returns and the handover completes.
    assert run.result.success, run.result.failure_detail


def test_no_gesture_ends_with_the_tool_held() -> None:
    cfg = default_config("demo")
    cfg = replace(cfg, perception="truth", receiver="reach-grasp-pull",
                  episode=replace(cfg.episode, gesture_timeout_s=2.0))
    run = run_scenario(cfg, None, plots=False)
    assert run.result.failure == "no_gesture"
    tr = run.result.trace
    assert tr["truth_robot_holds"][-1] == 1.0
    assert tr["tool_pos"][-1][2] > cfg.cell.scene.table_height_m + 0.05  # still held up, not dropped


def test_a_hand_never_shown_leaves_the_tool_on_the_table() -> None:
    cfg = replace(default_config("demo"), perception="truth", options={"hand_dropout": 1.0})
    run = run_scenario(cfg, None, plots=False)
    assert run.result.failure == "receiver_lost"
    assert "not tracked" in run.result.failure_detail
    tr = run.result.trace
    assert np.linalg.norm(tr["tool_pos"][-1] - tr["tool_pos"][0]) < 1e-3


def test_a_tool_never_found_is_reobserved_then_left_where_it_was() -> None:
    # The tool lies on the table, outside the camera's view (under its near edge).
    cfg = default_config("demo")
    cfg = replace(cfg, cell=replace(cfg.cell, tool_xy_m=(1.0, -0.65), tool_xy_range_m=(0.0, 0.0)))
    run = run_scenario(cfg, None, plots=False)
    assert run.result.failure == "perception_failed"
    assert sum(e["event"] == "tool_reobserve" for e in run.result.events) == cfg.episode.perception_attempts - 1
    tr = run.result.trace
    assert np.linalg.norm(tr["tool_pos"][-1] - tr["tool_pos"][0]) < 1e-3
    assert tr["gripper_cmd"][-1] == pytest.approx(0.0)


def test_the_baseline_preset_is_the_old_default() -> None:
    from robot_handover.eval.scenarios import apply_preset

    cfg = apply_preset(default_config("demo"), "baseline")
    assert (cfg.perception, cfg.hand_tracker, cfg.receiver, cfg.planner, cfg.transport, cfg.release) == (
        "truth", "truth", "reach-grasp-pull", "handle-first", "minjerk", "threshold")
    assert not cfg.episode.gesture_start
    # none of the full system's pace stays behind (the turn while lifting, the goal moved to
    # the held-out hand, the speed rule)
    from robot_handover.episode.runner import EpisodeConfig
    from robot_handover.eval.scenarios import FULL_PACE

    for k in FULL_PACE:
        if k not in ("approach_speed_rad_s", "cartesian_speed_m_s", "turn_speed_rad_s"):
            assert getattr(cfg.episode, k) == getattr(EpisodeConfig(), k), k
    with pytest.raises(KeyError, match="known presets"):
        apply_preset(cfg, "fastest")


def test_cell_config_default_is_unchanged_by_the_presets() -> None:
    assert default_config("demo").cell == CellConfig()


def test_the_workshop_hammer_is_carried_clear_of_the_waiting_hand() -> None:
    """The scanned hammer's "knock" presentation points its head at the receiver, whose open
    hand waits, held out, where the handle will come: a carry along the tool's axis would
    take the gripper through that hand (every seed ended ``contact_with_receiver``). The
    planner refuses such ways; the whole chain hands the hammer over, the robot kept off
    the hand."""
    from robot_handover.tools.loaders import default_workshop_root

    if not (default_workshop_root() / "hammer").is_dir():
        pytest.skip(f"Workshop Tools data set not found at {default_workshop_root()} (set HANDOVER_WORKSHOP_TOOLS)")
    cfg = default_config("demo")
    cfg = replace(cfg, tool="workshop:hammer", seed=0, episode=replace(cfg.episode, compute_budget_s=(0.1, 0.5)))
    run = run_scenario(cfg, None)
    assert run.result.success, run.result.failure_detail
    assert run.result.metrics["min_robot_receiver_distance_m"] > 0.0


def test_a_tool_too_long_to_stand_at_the_hand_is_leaned_and_handed_over() -> None:
    """The scanned hacksaw (48 cm) upright at the handover height of seed 2 reaches the
    table on every way there (``unreachable``); the safe strategy then leans it further
    (45-75 deg), the blade still down and away from the hand, and the whole chain hands it
    over."""
    from robot_handover.eval.scenarios import with_seed
    from robot_handover.planning.tool_centres import functional_centre_tool, handle_centre_tool
    from robot_handover.planning.tool_prep import prepare_tool
    from robot_handover.tools.loaders import default_workshop_root

    if not (default_workshop_root() / "hacksaw").is_dir():
        pytest.skip(f"Workshop Tools data set not found at {default_workshop_root()} (set HANDOVER_WORKSHOP_TOOLS)")
    cfg = with_seed(default_config("demo"), 2)
    cfg = replace(cfg, tool="workshop:hacksaw", episode=replace(cfg.episode, compute_budget_s=(0.1, 0.5)))
    run = run_scenario(cfg, None, plots=False)
    assert run.result.success, run.result.failure_detail
    pres = run.record["plans"]["presentation"]
    R = np.asarray(pres["T_world_tool_present"], float)[:3, :3]
    tool = prepare_tool("workshop:hacksaw")  # the model the episode planned with
    down = R @ (functional_centre_tool(tool) - handle_centre_tool(tool))
    tilt = float(np.degrees(np.arccos(-down[2] / np.linalg.norm(down))))
    assert 40.0 < tilt < 80.0, tilt  # leaned, not upright (<= 30 deg) and not pointing up


def test_the_workshop_allen_key_is_grasped_across_its_short_arm_and_handed_over() -> None:
    """Its short arm is 22 mm beyond the handle label, shorter than the pads and their
    clearance, so no grasp across or along the axis holds; ``safe`` then closes squarely
    across the arm (the footprint grasp) and presents it with its own checks."""
    from robot_handover.tools.loaders import default_workshop_root

    if not (default_workshop_root() / "allen-key").is_dir():
        pytest.skip(f"Workshop Tools data set not found at {default_workshop_root()} (set HANDOVER_WORKSHOP_TOOLS)")
    cfg = default_config("demo")
    cfg = replace(cfg, tool="workshop:allen-key", seed=0, episode=replace(cfg.episode, compute_budget_s=(0.1, 0.5)))
    run = run_scenario(cfg, None, plots=False)
    assert run.result.success, run.result.failure_detail
    assert run.record["plans"]["presentation"]["strategy"] == "safe"
    assert run.record["plans"]["grasp"]["part"] == "short_arm"
    assert run.result.metrics["robot_receiver_contacts"] == 0


def test_a_tool_pressing_on_the_arm_after_the_lift_stops_the_arm_holding_it() -> None:
    """The Workshop pliers at seed 2001 turn 23 deg in the pads through the lift and lean on
    the forearm: the wrist reads 28-70 N for their 6.2 N. That is named at once (the tool
    presses on something) before the carry; it had read as a drifting force sensor once the
    pliers came off the forearm in the carry."""
    from robot_handover.eval.scenarios import with_seed
    from robot_handover.tools.loaders import default_workshop_root

    if not (default_workshop_root() / "pliers").is_dir():
        pytest.skip(f"Workshop Tools data set not found at {default_workshop_root()} (set HANDOVER_WORKSHOP_TOOLS)")
    cfg = with_seed(default_config("demo"), 2001)
    cfg = replace(cfg, tool="workshop:pliers", episode=replace(cfg.episode, compute_budget_s=(0.1, 0.5)))
    run = run_scenario(cfg, None, plots=False)
    assert run.result.failure == "grasp_failed", run.result.failure_detail
    assert "presses on something" in run.result.failure_detail
    phases = [p["name"] for p in run.record["phases"]]
    assert "transport" not in phases  # stopped before the carry


#: The compute charges [s] (perception, planning, lift-and-turn timing, goal check) of a
#: seed-3 episode measured on the 2-core machine under load, in which the joint-torque
#: release let go with nobody holding the tool; replayed so that the episode is that one.
SEED3_CHARGES_S = (0.22106256500410382, 4.862752225999429, 0.16822200300521217, 0.00043478400039020926)


@pytest.mark.parametrize("seed, charges", [(3, SEED3_CHARGES_S), (4, None)])
def test_the_release_without_a_wrist_sensor_waits_for_the_receiver(seed: int, charges) -> None:
    """003's load from the shoulder-lift joint's torque (no wrist F/T): the joint is tared at
    the release's first reading, so the arm must have settled after the carry; tared while
    it rang, the settled arm read as the load gone and the gripper let go with nobody
    holding the tool (seed 3 with its measured charges). The release comes after the
    receiver holds the tool."""
    from robot_handover.eval.scenarios import with_seed

    cfg = with_seed(default_config("demo"), seed)
    ep = (replace(cfg.episode, compute_charges_s=charges) if charges is not None
          else replace(cfg.episode, compute_budget_s=(0.1, 0.5)))
    cfg = replace(cfg, release="grip-force-compliant-joint-torque", episode=ep)
    run = run_scenario(cfg, None, plots=False)
    m = run.result.metrics
    assert run.result.failure != "released_without_receiver"
    assert not run.record["metrics"].get("dropped")
    if "release_time_s" in m:
        assert m.get("receiver_holds_time_s") is not None and m["release_time_s"] >= m["receiver_holds_time_s"] - 0.002
