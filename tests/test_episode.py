"""One short end-to-end handover in the simulated cell, its record, and bad input."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from robot_handover.cli.main import main
from robot_handover.episode.failures import FAILURES
from robot_handover.eval.scenarios import (ScenarioConfig, baseline, config_from_dict, config_to_dict, default_config,
                                          run_scenario)

G = 9.81


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    """The default demo, its compute charged at a fixed budget (0.1 s per frame, 0.5 s per
    plan, as the benchmark) so that the episode does not depend on the test machine's load."""
    out = tmp_path_factory.mktemp("demo")
    cfg = default_config("demo")
    cfg = replace(cfg, episode=replace(cfg.episode, compute_budget_s=(0.1, 0.5)))
    return run_scenario(cfg, out), out


def test_demo_handover_succeeds(demo) -> None:
    run, _ = demo
    assert run.result.success, run.result.failure_detail
    assert run.result.failure is None
    names = [p["name"] for p in run.result.phases]
    assert names == ["perceive", "plan", "approach", "descend", "close", "lift", "gesture", "transport", "transfer",
                     "retract", "home"]


def test_the_default_is_the_whole_chain(demo) -> None:
    """The default demo runs every part of the full system, by its resolved name."""
    run, _ = demo
    scen = run.record["config"]["scenario"]
    assert (scen["preset"], scen["perception"], scen["hand_tracker"], scen["receiver"], scen["planner"],
            scen["transport"], scen["release"]) == ("full", "rgbd", "sim", "gesture", "auto-fallback", "dmp-r2",
                                                     "grip-force-compliant")
    assert scen["episode"]["task"] == "screw" and scen["episode"]["gesture_start"]
    ev = [e["event"] for e in run.result.events]
    assert "gesture_detected" in ev and ev.index("gesture_detected") < ev.index("released")
    m = run.result.metrics
    # Honest time: perception and planning were charged to the clock.
    assert m["compute_charged_s"] > 0.0
    assert m["episode_sim_time_s"] > m["compute_charged_s"]
    # The cycle the person waits, gesture to holding, is positive and shorter than the episode.
    assert 0.5 < m["cycle_time_s"] < m["episode_sim_time_s"]
    # 003's transfer: the load rises to the weight in a human-like time, little overshoot.
    assert 0.05 < m["transfer_time_s"] < 1.5
    assert m["merl_percent"] < 60.0
    assert not m["dropped"] and not m["released_on_bump"]


def test_the_arm_turns_while_lifting_within_its_joint_speed_limits(demo) -> None:
    """The turn into the delivery orientation runs during the lift (the receiver asks once
    the tool leaves the table), and no tick commands a joint faster than the UR5e allows."""
    from robot_handover.robot.description import DQ_MAX

    run, _ = demo
    turned = next(e for e in run.result.events if e["event"] == "turned")
    lift = next(p for p in run.result.phases if p["name"] == "lift")
    assert turned.get("during_lift") and lift["start_s"] < turned["t"] <= lift["end_s"] + 1e-9
    tr = run.result.trace
    dq = np.abs(np.diff(tr["q_cmd"], axis=0)) / np.diff(tr["t"])[:, None]
    assert np.all(dq <= np.asarray(DQ_MAX) * (1.0 + 1e-6)), dq.max(axis=0)


def test_the_planners_prediction_of_the_receivers_grasp_is_measured(demo) -> None:
    """The proxy places its palm by its own rule and seeded style; the episode measures the
    planner's prediction of it at the grasp: within the style's spread (10 mm along the
    handle, 5 deg of roll) plus the two rules' few millimetres, not zero by construction."""
    from robot_handover.sim.person import proxy_grasp as pg

    m = demo[0].result.metrics
    assert m["receiver_grasp_prediction_error_along_handle_m"] <= pg.ALONG_SPREAD_M + 0.003
    assert m["receiver_grasp_prediction_error_along_handle_m"] <= m["receiver_grasp_prediction_error_m"]
    assert m["receiver_grasp_prediction_error_m"] <= pg.ALONG_SPREAD_M + 0.006
    assert m["receiver_grasp_prediction_error_deg"] <= np.degrees(pg.ROLL_SPREAD_RAD) + 0.5
    assert m["receiver_grasp_prediction_error_m"] > 0.0


def test_the_handle_is_brought_to_the_held_out_hand(demo) -> None:
    """001: the receiver held the open hand out toward the robot; the carry's goal moved
    once toward it (by at most 20 cm) and the carry ended there."""
    run, _ = demo
    ev = [e for e in run.result.events if e["event"] == "goal_to_hand"]
    assert len(ev) == 1 and ev[0]["moved"], ev
    shift = np.asarray(ev[0]["shift_m"])
    assert 0.0 < np.linalg.norm(shift) <= 0.2 + 1e-9
    T_planned = np.asarray(run.record["plans"]["presentation"]["T_world_tool_present"])
    tr = run.result.trace
    names = [p["name"] for p in run.result.phases]
    end = next(p for p in run.result.phases if p["name"] == "transport")["end_s"]
    i = int(np.searchsorted(tr["t"], end))
    tool_end = np.asarray(tr["tool_pos"][i])
    assert "transfer" in names
    # the tool ended at the moved goal (within the perception's and the follower's error) ...
    assert np.linalg.norm(tool_end - (T_planned[:3, 3] + shift)) < 0.02
    # ... and not at the planned one, told apart by more than that error
    assert np.linalg.norm(tool_end - T_planned[:3, 3]) > 0.02


def test_wrist_sees_the_tool_weight_while_carrying_and_not_after(demo) -> None:
    run, _ = demo
    m = run.result.metrics
    weight = m["tool_weight_n"]
    # Carried by the DMP (peak acceleration ~1.5 m/s^2 << g), after the turn into the
    # delivery orientation: the median wrist load stays within 8 % of m g (the pads' hold
    # of the upright screwdriver shifts the reading by ~0.05 N, 5 %, measured).
    assert m["carry_load_median_n"] == pytest.approx(weight, rel=0.08)
    # After the release the wrist no longer carries it (within 10 % of the weight).
    assert abs(m["post_release_load_n"]) < 0.1 * weight


def test_receiver_ends_up_holding_the_tool_and_the_robot_kept_clear(demo) -> None:
    run, _ = demo
    tr = run.result.trace
    assert tr["truth_receiver_holds"][-1] == 1.0
    assert tr["truth_robot_holds"][-1] == 0.0
    assert 0.0 < run.result.metrics["min_robot_receiver_distance_m"] < 0.5
    # The handle was offered: the receiver's palm ends near the handle, the tool left with it.
    assert np.linalg.norm(tr["tool_pos"][-1] - tr["palm_pos"][-1]) < 0.15
    m = run.result.metrics
    assert m["robot_receiver_contacts"] == 0.0 and m["robot_receiver_contact_peak_n"] == 0.0


def test_the_opened_gripper_backs_out_as_soon_as_it_clears_the_part(demo) -> None:
    """The retreat starts once the pads are 80 % open and clear the held part by 10 mm a
    side, before the whole opening time (0.4 s): a receiver lifting the tool out meets no
    waiting pad. The fingers were open that wide when it started."""
    run, _ = demo
    res = run.result
    t_rel = res.metrics["release_time_s"]
    t_retract = next(p["start_s"] for p in res.phases if p["name"] == "retract")
    assert 0.05 < t_retract - t_rel < run.record["config"]["episode"]["open_s"]
    tr = res.trace
    i = int(np.searchsorted(tr["t"], t_retract))
    assert tr["gripper_opening"][i] >= 0.8 * 0.085 - 1e-3


def test_record_folder_has_the_promised_files_and_keys(demo) -> None:
    _, out = demo
    for name in ("episode.json", "trace.npz", "phases.png", "distance.png", "wrist_force.png"):
        assert (out / name).is_file(), name
    rec = json.loads((out / "episode.json").read_text())
    for key in ("success", "failure", "metrics", "phases", "config"):
        assert key in rec
    m = rec["metrics"]
    for key in ("peak_wrist_force_n", "min_robot_receiver_distance_m", "planning_wall_time_s",
                "execution_wall_time_s", "phase_transport_s", "merl_percent"):
        assert key in m, key
    tr = np.load(out / "trace.npz")
    n = len(tr["t"])
    for key in ("q", "tcp_pos", "tool_pos", "palm_pos", "wrench_force", "gripper_opening", "phase"):
        assert len(tr[key]) == n, key
    assert np.all(np.diff(tr["t"]) > 0)


def test_config_round_trips_through_the_record(demo) -> None:
    run, _ = demo
    cfg = config_from_dict(ScenarioConfig, run.record["config"]["scenario"])
    assert config_to_dict(cfg) == run.record["config"]["scenario"]


def test_same_seed_same_episode(demo) -> None:
    run, _ = demo
    # The same seed with the recorded compute charges (as ``handover replay`` does).
    again = run_scenario(config_from_dict(ScenarioConfig, run.record["config"]["scenario"]), None)
    assert again.result.metrics["episode_sim_time_s"] == run.result.metrics["episode_sim_time_s"]
    # The same episode up to floating-point rounding: threaded reductions (BLAS, the point-cloud
    # registration's OpenMP) may sum in another order under load; measured 1.3e-9 relative.
    for k in ("carry_load_median_n", "peak_wrist_force_n"):
        assert again.result.metrics[k] == pytest.approx(run.result.metrics[k], rel=1e-6, abs=1e-9)


def test_receiver_out_of_reach_ends_unreachable_not_a_crash() -> None:
    run = run_scenario(default_config("out-of-reach"), None)
    assert not run.result.success
    assert run.result.failure == "unreachable"
    assert "reach" in run.result.failure_detail
    assert run.result.failure in FAILURES


def test_tool_wider_than_the_gripper_is_infeasible(tmp_path) -> None:
    import trimesh

    from robot_handover.tools.model import ToolModel, ToolPart
    from robot_handover.kinematics.ik import DampedLeastSquaresIK
    from robot_handover.planning.grasp_topdown import plan_topdown_grasp
    from robot_handover.sim.cell import SimCell

    h = trimesh.creation.box([0.1, 0.03, 0.03])
    h.apply_translation([-0.1, 0, 0])
    b = trimesh.creation.box([0.1, 0.12, 0.03])
    b.apply_translation([0.0, 0, 0])
    tool = ToolModel("paddle", (ToolPart("handle", h, role="handle"), ToolPart("blade", b, role="functional")),
                     0.2, np.zeros(3), np.eye(3) * 1e-4)
    cell = SimCell(tool, seed=0)
    plan = plan_topdown_grasp(tool, cell.truth_T_world_tool(), 0.75, DampedLeastSquaresIK(cell.kinematics()), 0.085)
    assert not plan.feasible and plan.failure == "grasp_infeasible"
    assert "wider than the gripper" in plan.reason


def test_unknown_tool_name_lists_the_known_ones(capsys) -> None:
    assert main(["demo", "--tool", "no-such-tool", "--no-plots", "--out", "/tmp/unused-record"]) == 2
    err = capsys.readouterr().err
    assert "no-such-tool" in err and "screwdriver" in err


def test_unknown_scenario_and_part_names_are_refused(capsys) -> None:
    assert main(["demo", "--scenario", "nope"]) == 2
    assert "demo" in capsys.readouterr().err
    assert main(["demo", "--transport", "teleport"]) == 2
    assert "minjerk" in capsys.readouterr().err


def test_rgbd_perception_locates_the_tool_and_the_handover_succeeds() -> None:
    cfg = replace(default_config("demo"), perception="rgbd", seed=3)
    run = run_scenario(cfg, None)
    located = next(e for e in run.result.events if e["event"] == "tool_located")
    assert located["ok"] and located["source"] == "rgbd"
    # Paper-derived bound for a usable pose (issue 7): 5 mm median, 15 mm worst accepted.
    assert located["pose_error_m"] < 0.015
    assert run.result.success, run.result.failure_detail


def test_reactive_dmp_transport_hands_over_to_a_reaching_receiver() -> None:
    cfg = replace(baseline(default_config("demo")), transport="dmp-r2", receiver="straight", seed=1)
    run = run_scenario(cfg, None)
    assert run.result.success, run.result.failure_detail
    assert run.result.metrics["phase_transport_s"] < 6.0
