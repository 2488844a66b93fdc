"""The ``handover study perception`` command on a tiny configuration (smoke test with values)."""

from __future__ import annotations

import json
import os

os.environ.setdefault("MUJOCO_GL", "egl")

from robot_handover.cli.main import main  # noqa: E402


def test_study_perception_writes_table_results_config_and_plot(tmp_path, capsys) -> None:
    out = tmp_path / "study"
    assert main(["study", "perception", "--tools", "hammer", "--scenes", "2", "--out", str(out)]) == 0
    for name in ("table.md", "results.json", "config.json", "perception.png"):
        assert (out / name).is_file()
    res = json.loads((out / "results.json").read_text())
    row = res["summary"][0]
    assert row["tool"] == "hammer" and row["scenes"] == 2
    assert row["trans_med_mm"] < 5.0 and row["rot_med_deg"] < 3.0
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["tools"] == ["hammer"] and cfg["perception"]["registration"]["min_fitness"] > 0
    assert "hammer" in capsys.readouterr().out
