"""Property-based tests of the readers and parsers at the boundary: whatever the input,
the answer is a valid result or a clear error (a HandoverError, a missing file, or
argparse's exit 2), never another exception."""

from __future__ import annotations

import argparse
import copy
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from robot_handover.cli.commands._inputs import MAX_SEED, parse_seeds, seed_value
from robot_handover.cli.main import build_parser
from robot_handover.errors import HandoverError
from robot_handover.eval.plan_report import pose_from_text
from robot_handover.eval.record import RECORD_VERSION, load_record
from robot_handover.skills.io import load_skill
from robot_handover.skills.usage import shipped_skills_dir
from robot_handover.tools.model import ToolModel
from robot_handover.tools.registry import get_tool, list_tools

FUZZ = settings(max_examples=60, deadline=None, database=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
#: JSON values of any shape.
JSON = st.recursive(
    st.none() | st.booleans() | st.integers(-10**12, 10**12) | st.floats(allow_nan=False) | st.text(max_size=12),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4),
    max_leaves=12,
)
#: Text that looks like what people type for seeds and poses.
NUMBERISH = st.text(alphabet="0123456789-,. eE+xa\t", max_size=16)


# -- command-line values -------------------------------------------------------------------


@FUZZ
@given(st.one_of(NUMBERISH, st.text(max_size=12)))
def test_seed_sets_parse_or_fail_clearly(text: str) -> None:
    try:
        seeds = parse_seeds(text)
    except HandoverError:
        return
    assert seeds and all(isinstance(s, int) and 0 <= s <= MAX_SEED for s in seeds)
    assert len(set(seeds)) == len(seeds)


@FUZZ
@given(st.integers(0, 500), st.integers(0, 500))
def test_ranges_are_inclusive_and_never_reversed(a: int, b: int) -> None:
    if b < a:
        with pytest.raises(HandoverError, match="empty range"):
            parse_seeds(f"{a}-{b}")
    else:
        assert parse_seeds(f"{a}-{b}") == list(range(a, b + 1))


@FUZZ
@given(st.one_of(NUMBERISH, st.text(max_size=10)))
def test_one_seed_parses_or_is_a_usage_error(text: str) -> None:
    try:
        v = seed_value(text)
    except argparse.ArgumentTypeError:
        return
    assert isinstance(v, int) and 0 <= v <= MAX_SEED and int(text) == v


@FUZZ
@given(st.one_of(NUMBERISH, st.lists(st.floats(-2, 2), min_size=6, max_size=8).map(lambda v: " ".join(map(str, v)))))
def test_poses_parse_to_a_rigid_transform_or_fail_clearly(text: str) -> None:
    try:
        T = pose_from_text(text, "--manipulandum-pose")
    except HandoverError:
        return
    assert T.shape == (4, 4) and np.all(np.isfinite(T))
    np.testing.assert_allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-6)


@FUZZ
@given(st.text(alphabet="abcdefghijklmnopqrstuvwxyz_-:0123456789", min_size=1, max_size=20))
def test_tool_names_resolve_or_fail_clearly(name: str) -> None:
    try:
        tool = get_tool(name)
    except (HandoverError, FileNotFoundError):
        return
    # what resolves is a name the registry lists (the alphabet makes no mesh path), a real tool
    assert name in list_tools(include_workshop=True), name
    assert isinstance(tool, ToolModel) and tool.mass_kg > 0 and tool.parts


@pytest.fixture(scope="module")
def parser() -> argparse.ArgumentParser:
    return build_parser()


@FUZZ
@given(st.sampled_from(["--seed", "--scenario", "--tool", "--manipulandum-pose", "--bogus"]),
       st.one_of(NUMBERISH, st.text(max_size=10)))
def test_demo_arguments_parse_or_exit_2(parser, option: str, value: str) -> None:
    try:
        args = parser.parse_args(["demo", option, value])
    except SystemExit as e:
        assert e.code == 2
        return
    assert args.command == "demo"


# -- the record loader -------------------------------------------------------------------------


def _valid_record() -> dict:
    return {"record_version": RECORD_VERSION, "success": True, "failure": None, "failure_detail": "",
            "metrics": {"episode_sim_time_s": 1.0}, "phases": [], "events": [], "plans": [],
            "config": {"scenario": {"name": "demo", "seed": 3}, "episode": {}}}


def _set_path(doc: dict, path: list[str], value) -> dict:
    d = doc
    for k in path[:-1]:
        d = d[k]
    d[path[-1]] = value
    return doc


FIELDS = [["record_version"], ["success"], ["metrics"], ["config"], ["config", "scenario"],
          ["config", "scenario", "seed"], ["phases"], ["new_key"]]


@FUZZ
@given(st.sampled_from(FIELDS), JSON)
def test_record_loader_checks_each_field(tmp_path_factory, path: list[str], value) -> None:
    p = tmp_path_factory.mktemp("rec") / "episode.json"
    p.write_text(json.dumps(_set_path(copy.deepcopy(_valid_record()), path, value)))
    try:
        rec = load_record(p)
    except HandoverError:
        return
    assert isinstance(rec["success"], bool) and isinstance(rec["config"]["scenario"], dict)
    seed = rec["config"]["scenario"].get("seed", 0)
    assert isinstance(seed, int) and not isinstance(seed, bool) and seed >= 0


@FUZZ
@given(st.one_of(JSON.map(json.dumps), st.binary(max_size=64).map(lambda b: b.decode("latin-1")),
                 st.integers(0, 200).map(lambda n: json.dumps(_valid_record())[:n])))
def test_record_loader_on_any_text(tmp_path_factory, text: str) -> None:
    p = tmp_path_factory.mktemp("rec") / "episode.json"
    p.write_bytes(text.encode("latin-1", errors="replace"))
    try:
        rec = load_record(p)
    except HandoverError:
        return
    assert isinstance(rec, dict) and isinstance(rec["success"], bool)


# -- the skill reader ----------------------------------------------------------------------------


@pytest.fixture(scope="module")
def skill_doc() -> dict:
    return json.loads((shipped_skills_dir() / "stir.json").read_text())


def _skill_copy(folder: Path, doc: dict) -> Path:
    shutil.copy(shipped_skills_dir() / "stir.npz", folder / "stir.npz")
    jp = folder / "stir.json"
    jp.write_text(json.dumps(doc))
    return jp


SKILL_FIELDS = ["format", "version", "task", "task_type", "source_part_names", "source_part_roles",
                "contact_pose_class", "trajectory", "T_goal_tool_hover", "n_demos", "stats", "arrays"]


@FUZZ
@given(st.sampled_from(SKILL_FIELDS), JSON)
def test_skill_reader_checks_each_field(tmp_path_factory, skill_doc, field: str, value) -> None:
    doc = copy.deepcopy(skill_doc)
    doc[field] = value
    jp = _skill_copy(tmp_path_factory.mktemp("skill"), doc)
    try:
        skill = load_skill(jp)
    except (HandoverError, FileNotFoundError):
        return
    assert skill.task == doc["task"] and skill.source_points_tool.shape[1] == 3


@FUZZ
@given(st.floats(0.0, 1.0), st.binary(min_size=0, max_size=8))
def test_skill_reader_on_a_damaged_npz(tmp_path_factory, skill_doc, keep: float, junk: bytes) -> None:
    folder = tmp_path_factory.mktemp("skill")
    jp = _skill_copy(folder, skill_doc)
    data = (folder / "stir.npz").read_bytes()
    cut = int(keep * len(data))
    (folder / "stir.npz").write_bytes(data[:cut] + junk + data[cut + len(junk):] if keep < 1.0 else data)
    try:
        skill = load_skill(jp)
    except HandoverError:
        return
    assert skill.task == "stir" and np.all(np.isfinite(skill.source_points_tool))
