"""A tool's designated tasks are a field of the tool model, set where the tool is made:
the same, for every library and Workshop tool, as the rule by a word of the tool's name
that the planning layer applied before (computed here), and validated task names."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from robot_handover.planning.strategies import designated_tasks, task_level
from robot_handover.skills.tasks import known_tasks
from robot_handover.tools import get_tool, list_tools
from robot_handover.tools.designated import TASK_NAMES, designated_tasks_from_name
from robot_handover.tools.loaders import default_workshop_root, load_mesh_tool, workshop_tool_names
from robot_handover.tools.model import ToolModel, ToolPart

#: The rule of ``planning.strategies`` before the field: a word of the tool's name.
_OLD_WORDS = {"spoon": ("stir",), "ladle": ("stir",), "screwdriver": ("screw",), "knife": ("cut",),
              "hammer": ("knock",), "mallet": ("knock",), "spatula": ("push",)}


def _old_rule(name: str) -> tuple[str, ...]:
    word_of_name = name.lower().split(":")[-1]
    out: tuple[str, ...] = ()
    for word, tasks in _OLD_WORDS.items():
        if word in word_of_name:
            out += tasks
    return out


#: What each tool was designated by the old rule (listed, so that a change shows here).
EXPECTED = {"chisel": (), "hammer": ("knock",), "knife": ("cut",), "ladle": ("stir",), "mallet": ("knock",),
            "metal_spoon": ("stir",), "screwdriver": ("screw",), "spatula": ("push",), "spoon": ("stir",),
            "stubby_screwdriver": ("screw",), "wrench": (),
            "workshop:adjustable-wrench": (), "workshop:allen-key": (), "workshop:c-clamp": (), "workshop:hacksaw": (),
            "workshop:hammer": ("knock",), "workshop:measuring-tape": (), "workshop:pliers": (), "workshop:ruler": (),
            "workshop:screwdriver": ("screw",), "workshop:vise-grip": ()}


def test_the_task_names_are_the_task_registry() -> None:
    assert list(TASK_NAMES) == known_tasks()


@pytest.mark.parametrize("name", list_tools())
def test_library_tool_keeps_the_designated_tasks_of_the_name_rule(name: str) -> None:
    tool = get_tool(name)
    assert tool.designated_tasks == designated_tasks(tool) == _old_rule(tool.name) == EXPECTED[name]


def test_every_workshop_tool_keeps_the_designated_tasks_of_the_name_rule() -> None:
    names = workshop_tool_names(default_workshop_root())
    if not names:
        pytest.skip("the Workshop Tools data set is absent")
    for n in names:
        tool = get_tool("workshop:" + n)
        assert tool.designated_tasks == designated_tasks(tool) == _old_rule(tool.name), n
        assert tool.designated_tasks == EXPECTED["workshop:" + n], n


def test_every_library_tool_is_listed() -> None:
    assert set(list_tools()) <= set(EXPECTED)


@pytest.mark.parametrize("name", ["scan", "my_hammer", "Kitchen:Spoon-2", "spoon_knife", "wrench", "ladle.v3"])
def test_the_name_rule_is_the_old_rule(name: str) -> None:
    assert designated_tasks_from_name(name) == _old_rule(name)


def _box_tool(**kw) -> ToolModel:
    box = trimesh.creation.box((0.2, 0.03, 0.02))
    return ToolModel(name="box", parts=(ToolPart("body", box, role="functional"),), mass_kg=0.1,
                     com_tool_m=np.zeros(3), inertia_com_kgm2=np.eye(3) * 1e-4, **kw)


def test_a_bare_mesh_gets_the_name_rule(tmp_path) -> None:
    path = tmp_path / "old_hammer.stl"
    trimesh.creation.box((0.3, 0.03, 0.025)).export(path)
    assert load_mesh_tool(path).designated_tasks == ("knock",)
    assert load_mesh_tool(path, name="probe").designated_tasks == ()


def test_the_field_decides_the_level_not_the_name() -> None:
    tool = _box_tool(designated_tasks=["cut"])
    assert tool.designated_tasks == ("cut",)
    assert task_level(tool, "cut", "world", False) == "I"
    assert task_level(tool, "stir", "world", False) == "II"
    assert _box_tool().designated_tasks == ()


@pytest.mark.parametrize("bad", [("juggle",), "stir", 3])
def test_an_unknown_designated_task_is_refused(bad) -> None:
    with pytest.raises(ValueError, match="designated"):
        _box_tool(designated_tasks=bad)
