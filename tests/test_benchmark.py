"""The benchmark: splits, protocol checks, statistics, resumable runner, bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest

from robot_handover.episode.runner import PHASES
from robot_handover.eval.benchmark import protocol as P
from robot_handover.eval.benchmark import runner as R
from robot_handover.eval.benchmark import splits as S
from robot_handover.eval.benchmark import stats
from robot_handover.geometry import R_from_axis_angle, R_to_quat
from robot_handover.planning.strategies import functional_centre_tool, handle_centre_tool
from robot_handover.tools.library import library_names
from robot_handover.tools.registry import get_tool


# ----------------------------------------------------------------------------- splits


def test_splits_are_fixed_and_versioned():
    a, b = S.get_split("seen"), S.get_split("seen@v1")
    assert a.specs == b.specs and a.label == "seen@v1"
    assert len(a.specs) == 5 * len(library_names())
    assert [s.seed for s in a.specs[:5]] == [1000, 1001, 1002, 1003, 1004]
    place = S.get_split("placement")
    assert len(place.specs) == len(S.PLACEMENT_X_M) * len(S.PLACEMENT_Y_M) * len(S.PLACEMENT_Z_M) * 2
    cfg = S.BenchEpisode(place.specs[0], S.PART_CONFIGS["baseline"]).scenario()
    assert cfg.cell.hand_rest_range_m == (0.0, 0.0, 0.0) and cfg.cell.hand_rest_m == place.specs[0].hand_rest_m
    beh = S.get_split("behaviour")
    assert {s.receiver for s in beh.specs} == set(S.parts.RECEIVERS)
    eps = S.episodes([a], S.part_configs("default,planner=typical"), subset=11)
    assert len(eps) == 22 and len({e.episode_id for e in eps}) == 22
    assert len({e.spec.tool for e in eps}) == 11  # the subset touches every tool once


def test_the_people_split_and_hand_physical_run_the_physical_person():
    """``people`` is the screwdriver handed to each person profile; ``hand=physical`` runs
    the other splits with the physical person, mapping a plain take to the typical person
    and a proxy behaviour to its person's analogue, and leaves out those without one."""
    people = S.get_split("people@v1")
    assert len(people.specs) == 5 * len(S.PEOPLE_PROFILES)
    ep = S.BenchEpisode(people.specs[-1], S.PART_CONFIGS["baseline"])
    cfg = ep.scenario()
    assert (cfg.hand, cfg.receiver, cfg.preset) == ("physical", people.specs[-1].receiver, "baseline")
    from robot_handover.sim.person.population import profile_names

    assert set(S.PEOPLE_PROFILES) <= set(profile_names())
    beh = S.get_split("behaviour")
    phys = S.episodes([beh], S.part_configs("hand=physical"))
    assert {e.spec.receiver for e in phys} == set(S.parts.PLAIN_TAKE_RECEIVERS) | set(S.PERSON_ANALOGUE)
    by = {e.spec.receiver: e.scenario() for e in phys}
    assert by["withdraw"].receiver == "withdraws" and by["gesture"].receiver == "typical"
    assert all(c.hand == "physical" for c in by.values())
    assert len(S.episodes([beh], S.part_configs("default"))) == len(beh.specs)  # the proxy runs every behaviour
    assert S.BenchEpisode(beh.specs[0], S.PART_CONFIGS["default"]).scenario().hand == "proxy"
    assert len(S.episodes([people], S.part_configs("default,baseline,hand=physical"))) == 2 * len(people.specs)


def test_unknown_split_version_and_parts_are_named():
    with pytest.raises(KeyError, match="unknown split 'nope'.*seen"):
        S.get_split("nope")
    with pytest.raises(KeyError, match="version 'v1'.*not 'v9'"):
        S.get_split("seen@v9")
    with pytest.raises(KeyError, match="unknown part configuration 'planner=x'"):
        S.part_configs("planner=x")
    assert [c.name for c in S.part_configs("alternatives")] == list(S.ALTERNATIVES)


def test_tools_dir_split(tmp_path):
    with pytest.raises(ValueError, match="holds no meshes"):
        S.tools_dir_split(tmp_path)
    with pytest.raises(FileNotFoundError, match="is not a folder"):
        S.tools_dir_split(tmp_path / "absent")
    import trimesh

    trimesh.creation.box((0.2, 0.03, 0.03)).export(tmp_path / "bar.stl")
    sp = S.tools_dir_split(tmp_path)
    assert sp.name == "novel-dir" and len(sp.specs) == 5 and sp.specs[0].tool.endswith("bar.stl")


# ----------------------------------------------------------------------------- stats


def test_wilson_and_bootstrap():
    lo, hi = stats.wilson(0, 10)
    assert lo == 0.0 and 0.25 < hi < 0.35  # 0/10: [0, 0.278], not a collapsed [0, 0]
    lo, hi = stats.wilson(67, 100)
    assert abs(lo - 0.573) < 0.005 and abs(hi - 0.754) < 0.005
    d, lo, hi = stats.newcombe_diff(8, 10, 2, 10)
    assert abs(d - 0.6) < 1e-12 and lo < d < hi and 0.1 < lo < 0.35
    assert stats.bootstrap_median([1.0, 2.0, 3.0]) is None
    m, lo, hi = stats.bootstrap_median(np.arange(50.0))
    assert m == 24.5 and lo < m < hi


# ----------------------------------------------------------------------------- protocol


def _synthetic(tool, n=600, palm_offset=(-0.12, 0.0, 0.0), rest_offset=(-0.2, 0.0, -0.05), roll_deg=0.0,
               tilt_deg=0.0, handle_contact=0.0, release_k=500, take_k=450, failure=None):
    """A hand-made record/trace: the tool held 5 cm below the TCP, transport from tick
    100, transfer from 400, the palm fixed near the handle."""
    dt = 0.01
    t = np.arange(n) * dt
    phase = np.full(n, PHASES.index("lift"))
    phase[100:] = PHASES.index("transport")
    phase[400:] = PHASES.index("transfer")
    phase[550:] = PHASES.index("retract")
    p_tool = np.array([0.35, 0.5, 1.0])
    tcp = np.tile(p_tool + [0, 0, 0.05], (n, 1))
    q_tcp = np.tile(R_to_quat(np.eye(3)), (n, 1))
    q_tool = np.tile(R_to_quat(np.eye(3)), (n, 1))
    ramp = np.clip((np.arange(n) - 150) / 100.0, 0, 1)
    for k in range(n):
        Rk = R_from_axis_angle([1, 0, 0], np.radians(roll_deg * ramp[k])) @ R_from_axis_angle(
            [0, 1, 0], np.radians(tilt_deg * ramp[k]))
        q_tool[k] = R_to_quat(Rk)
    h = p_tool + handle_centre_tool(tool)
    palm = np.tile(h + palm_offset, (n, 1))
    palm[0] = h + np.asarray(rest_offset)
    taking = np.zeros(n)
    taking[take_k:] = 1.0
    tr = {"t": t, "phase": phase, "tcp_pos": tcp, "tcp_quat": q_tcp, "tool_pos": np.tile(p_tool, (n, 1)),
          "tool_quat": q_tool, "palm_pos": palm, "truth_receiver_taking": taking,
          "truth_finger_handle_contacts": np.full(n, handle_contact)}
    rec = {"success": failure is None, "failure": failure, "failure_detail": "", "phases": [],
           "events": [] if failure is None else [{"t": float(t[300]), "event": "failure"}],
           "metrics": {"release_time_s": float(t[release_k]), "min_robot_receiver_distance_m": 0.03}}
    return rec, tr


def test_protocol_passes_a_clean_handover_and_names_each_failure():
    tool = get_tool("screwdriver")
    assert P.evaluate(*_synthetic(tool), tool).success
    cases = {
        "stability": dict(tilt_deg=20.0),
        "reach": dict(rest_offset=(-0.6, 0.0, 0.0)),
        "affordance": dict(handle_contact=2.0),
        "transfer": dict(release_k=420),  # released before the hand closed (take at 450)
        "plan": dict(failure="unreachable"),
    }
    for check, kw in cases.items():
        v = P.evaluate(*_synthetic(tool, **kw), tool)
        assert not v.success and v.first_failure == check, (check, v)
    # The hazard (the tip, +x) pointing at a palm 10 cm beyond it.
    c_f = functional_centre_tool(tool) - handle_centre_tool(tool)
    v = P.evaluate(*_synthetic(tool, palm_offset=tuple(c_f + [0.10, 0, 0])), tool)
    assert v.first_failure in ("safety",) and v.checks[5].value < 45.0
    # Time: released at 40 s (limit 30 s).
    rec, tr = _synthetic(tool)
    rec["metrics"]["release_time_s"] = 40.0
    assert P.evaluate(rec, tr, tool).first_failure == "time"


def test_stability_ignores_a_roll_the_shape_cannot_show():
    """A round shaft rolling about its own axis in the pads does not move the tool's shape
    (the screwdriver is continuously symmetric about x); a tilt of the same size does."""
    tool = get_tool("screwdriver")
    roll = P.evaluate(*_synthetic(tool, roll_deg=25.0), tool).checks[2]
    tilt = P.evaluate(*_synthetic(tool, tilt_deg=25.0), tool).checks[2]
    assert roll.passed and tilt.passed is False
    assert "25.0 deg" in tilt.detail


def test_first_failure_follows_the_order():
    tool = get_tool("screwdriver")
    v = P.evaluate(*_synthetic(tool, tilt_deg=20.0, handle_contact=1.0, release_k=420), tool)
    failed = [c.name for c in v.checks if c.passed is False]
    assert failed == ["stability", "affordance", "transfer"] and v.first_failure == "stability"


# ----------------------------------------------------------------------------- monitor


def test_monitor_contact_pass_matches_the_cell():
    """SimMonitor's one-pass contact reading gives the cell's values tick by tick."""
    from robot_handover.eval.scenarios import default_config, run_scenario
    from robot_handover.sim.truth import SimMonitor

    seen = []

    class Checking(SimMonitor):
        def sample(self):
            s = super().sample()
            c = self.cell
            seen.append((s["robot_holds"] == float(c.truth_robot_holding()),
                         abs(s["grip_force_n"] - c.truth_grip_force_n()) < 1e-9, s["robot_holds"]))
            return s

    cfg = S.BenchEpisode(S.EpisodeSpec("t", "v", 0, "spoon", 1002), S.PART_CONFIGS["baseline"]).scenario()
    out = run_scenario(cfg, plots=False, monitor_factory=Checking)
    assert out.record["failure"] == "grasp_failed"
    assert len(seen) > 1000 and all(a and b for a, b, _ in seen)


# ----------------------------------------------------------------------------- runner


def short_episodes():
    """Three short episodes: two that end while planning, one whose grasp fails."""
    d = S.PART_CONFIGS["baseline"]
    specs = [S.EpisodeSpec("t", "v1", 0, "knife", 1002),
             S.EpisodeSpec("t", "v1", 1, "screwdriver", 7, hand_rest_m=(0.6, 1.45, 0.95)),
             S.EpisodeSpec("t", "v1", 2, "spoon", 1002)]
    return [S.BenchEpisode(s, d) for s in specs]


def test_resume_after_an_interruption_loses_and_repeats_nothing(tmp_path):
    eps = short_episodes()

    def stop_after_first(row):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        R.run_benchmark(eps, tmp_path, progress=False, on_row=stop_after_first)
    first = R.read_results(tmp_path / R.RESULTS)
    assert len(first) == 1
    with open(tmp_path / R.RESULTS, "a") as f:
        f.write('{"episode_id": "t@v1/default/torn')  # a write cut off mid-line
    rows = R.run_benchmark(eps, tmp_path, progress=False)
    lines = (tmp_path / R.RESULTS).read_text().splitlines()
    assert len(lines) == 3 and all(json.loads(x) for x in lines)
    assert [r["episode_id"] for r in rows] == [e.episode_id for e in eps]
    assert rows[0]["finished_at"] == first[0]["finished_at"]  # not run again
    by = {r["spec"]["tool"]: r for r in rows}
    assert by["knife"]["first_failure"] == "plan" and by["spoon"]["first_failure"] == "stability"
    assert rows[1]["failure"] == "unreachable" and rows[1]["scenario"]["cell"]["hand_rest_m"] == [0.6, 1.45, 0.95]
    # A different run in the same folder is refused.
    with pytest.raises(ValueError, match="different benchmark run"):
        R.run_benchmark(eps[:2], tmp_path, progress=False)


def test_bad_input_gets_a_clear_error(tmp_path, capsys):
    from robot_handover.cli.main import main

    assert main(["benchmark", "run", "--split", "nosuch", "--out", str(tmp_path / "a")]) == 2
    assert "unknown split 'nosuch'" in capsys.readouterr().err
    (tmp_path / "empty").mkdir()
    assert main(["benchmark", "run", "--tools-dir", str(tmp_path / "empty"),
                 "--out", str(tmp_path / "b")]) == 2
    assert "holds no meshes" in capsys.readouterr().err
    assert main(["benchmark", "run", "--address", "127.0.0.1:9", "--out", str(tmp_path / "c")]) == 2
    assert "no Ray cluster answers at '127.0.0.1:9'" in capsys.readouterr().err
    assert not (tmp_path / "c").exists()


def test_unlabelled_meshes_get_inferred_parts_in_a_copy(tmp_path):
    import trimesh

    from robot_handover.tools.loaders import default_workshop_root

    src = default_workshop_root() / "screwdriver" / "mesh.ply"
    if not src.is_file():
        pytest.skip(f"the Workshop Tools data set is not at {src.parent.parent}")
    meshes = tmp_path / "meshes"
    meshes.mkdir()
    m = trimesh.load(src, force="mesh")
    m.apply_scale(1e-3)  # the data set is in millimetres, a bare mesh file in metres
    m.export(meshes / "screwdriver.stl")
    sp = S.with_inferred_parts(S.tools_dir_split(meshes), tmp_path / "run" / "tools")
    copy = tmp_path / "run" / "tools" / "screwdriver.stl"
    assert {s.tool for s in sp.specs} == {str(copy)} and (copy.parent / "screwdriver.parts.json").is_file()
    assert get_tool(str(copy)).parts_with_role("handle") and not get_tool(str(meshes / "screwdriver.stl")).parts_with_role("handle")
    assert sorted(p.name for p in meshes.iterdir()) == ["screwdriver.stl"]  # the user's folder untouched
    # the copy's labels are the inference's cut itself (faces split at the plane), as an
    # episode with infer_parts sees it
    from robot_handover.planning.handle_inference import tool_with_inferred_parts

    _, inf = tool_with_inferred_parts(get_tool(str(meshes / "screwdriver.stl")))
    H = np.concatenate([np.asarray(p.mesh.vertices) for p in get_tool(str(copy)).parts_with_role("handle")])
    assert inf.axis_coordinate(H).max() == pytest.approx(inf.handle_interval_m[1], abs=1e-6)


def test_reach_reads_the_first_palm_the_tracker_saw_and_the_row_is_json():
    """The hand tracker's first frames come some ticks into an episode (the trace's first
    palm rows are NaN): the resting palm is the first one seen, and a verdict with an
    unmeasured value still writes as strict JSON."""
    import json

    tool = get_tool("screwdriver")
    rec, tr = _synthetic(tool)
    tr["palm_pos"] = tr["palm_pos"].copy()
    tr["palm_pos"][1] = tr["palm_pos"][0]
    tr["palm_pos"][0] = np.nan
    v = P.evaluate(rec, tr, tool)
    assert v.success, v
    reach = next(c for c in v.checks if c.name == "reach")
    assert np.isfinite(reach.value) and reach.passed
    far = _synthetic(tool, rest_offset=(-0.6, 0.0, 0.0))
    far[1]["palm_pos"] = far[1]["palm_pos"].copy()
    far[1]["palm_pos"][1] = far[1]["palm_pos"][0]
    far[1]["palm_pos"][0] = np.nan
    assert P.evaluate(*far, tool).first_failure == "reach"
    tr["palm_pos"][:] = np.nan
    v = P.evaluate(rec, tr, tool)
    json.dumps(v.to_dict(), allow_nan=False)
