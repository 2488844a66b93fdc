"""The system study's scaffold: resume from its rows, the summary, bad input."""

from __future__ import annotations

import json

import pytest

from robot_handover.eval.studies import system_study as ss


def _row(variant, tool, seed, ok, hand="proxy", **m):
    return {"variant": variant, "tool": tool, "seed": seed, "hand": hand, "success": ok,
            "failure": None if ok else "timeout", "detail": "", **m}


def test_a_rerun_resumes_from_the_rows_and_summarises(tmp_path) -> None:
    rows = [_row("full", "screwdriver", 0, True, merl_percent=10.0, cycle_time_s=4.0, robot_idle_share=0.2),
            _row("full", "screwdriver", 1, True, merl_percent=14.0, cycle_time_s=5.0, robot_idle_share=0.4),
            _row("baseline", "screwdriver", 0, False), _row("baseline", "screwdriver", 1, True, merl_percent=60.0)]
    (tmp_path / "rows.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    cfg = ss.SystemStudyConfig(variants=("full", "baseline"), tools=("screwdriver",), seeds=(0, 1))
    summary = ss.run_study(cfg, tmp_path)  # every trial is in the rows: nothing runs
    by = {s["variant"]: s for s in summary}
    assert (by["full"]["successes"], by["full"]["episodes"]) == (2, 2)
    assert by["full"]["merl_percent"] == pytest.approx(12.0)
    assert by["full"]["cycle_time_s"] == pytest.approx(4.5)
    assert by["baseline"]["failures"] == {"timeout": 1}
    assert by["baseline"]["merl_percent"] == pytest.approx(60.0)  # medians over successes only
    table = (tmp_path / "table.md").read_text()
    assert "| full | 2/2 |" in table and "| screwdriver | 2/2 | 1/2 |" in table
    assert json.loads((tmp_path / "config.json").read_text())["variants"] == ["full", "baseline"]
    assert (tmp_path / "system.png").stat().st_size > 1000


def test_the_proxy_and_the_physical_person_are_summarised_side_by_side(tmp_path) -> None:
    rows = [_row("full", "screwdriver", 0, True, merl_percent=10.0),
            _row("full", "screwdriver", 0, False, hand="physical"),
            _row("full", "screwdriver", 1, True, merl_percent=12.0),
            _row("full", "screwdriver", 1, True, hand="physical", merl_percent=30.0)]
    (tmp_path / "rows.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    cfg = ss.SystemStudyConfig(variants=("full",), tools=("screwdriver",), seeds=(0, 1), hands=("proxy", "physical"))
    by = {s["variant"]: s for s in ss.run_study(cfg, tmp_path)}
    assert set(by) == {"full [proxy]", "full [physical]"}
    assert (by["full [proxy]"]["successes"], by["full [physical]"]["successes"]) == (2, 1)
    assert by["full [physical]"]["merl_percent"] == pytest.approx(30.0)
    table = (tmp_path / "table.md").read_text()
    assert "| full [physical] | 1/2 |" in table and "| screwdriver | 2/2 | 1/2 |" in table
    with pytest.raises(ValueError, match="known: proxy, physical"):
        ss.SystemStudyConfig(hands=("robotic",))


def test_unknown_variant_is_refused_with_the_known_ones() -> None:
    with pytest.raises(ValueError, match="known"):
        ss.SystemStudyConfig(variants=("fastest",))
    with pytest.raises(ValueError, match="at least one"):
        ss.SystemStudyConfig(tools=())


def test_every_variant_builds_a_configuration() -> None:
    from robot_handover.eval.scenarios import default_config

    for name, change in ss.VARIANTS.items():
        cfg = change(default_config("demo"))
        assert cfg.tool == "screwdriver", name
    assert ss.VARIANTS["baseline"](default_config("demo")).preset == "baseline"


def test_hazard_angle_reads_the_trace_of_the_transport() -> None:
    """The functional end pointing straight at the palm reads 0 deg, away from it 180 deg."""
    from types import SimpleNamespace

    import numpy as np

    from robot_handover.tools import get_tool

    tool = get_tool("screwdriver")
    n = 60
    tr = {"phase": np.full(n, 7), "tool_quat": np.tile([1.0, 0, 0, 0], (n, 1)), "tool_pos": np.zeros((n, 3)),
          "palm_pos": np.tile([1.0, 0, 0], (n, 1))}
    toward = ss._hazard_min_angle_deg(SimpleNamespace(trace=tr), tool)
    tr["palm_pos"] = np.tile([-1.0, 0, 0], (n, 1))
    away = ss._hazard_min_angle_deg(SimpleNamespace(trace=tr), tool)
    assert toward is not None and away is not None
    assert min(toward, away) < 20.0 and max(toward, away) > 160.0
