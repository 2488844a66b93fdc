"""The layer rule of the architecture: a lower layer never imports a higher one, and
nothing below ``sim`` imports ``sim``. Checked on the source, statically."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "robot_handover"
#: Layer of each top-level module or package; ``signals`` (plain sensor value types) and
#: ``refusal`` (typed refusals of planners and perception) are the bottom, ``kinematics``
#: sits on geometry.
LAYERS = {
    "signals": 0, "refusal": 0, "geometry": 1, "kinematics": 1.5, "tools": 2, "perception": 3, "skills": 4, "planning": 5,
    "control": 6, "robot": 7, "sim": 8, "episode": 9, "eval": 10, "cli": 11,
}
#: Deliberate exceptions, each with its reason.
ALLOWED: dict[tuple[str, str], str] = {
    # The control seam's thin alias of the solver that lives in kinematics (same layer
    # direction: control imports kinematics).
}


#: Old homes kept as thin re-exports of names that moved up a layer: each file holds its
#: docstring and imports from the named new home only (checked below), so no logic stays.
RE_EXPORTS: dict[str, str] = {
    # Paper 004's executor and its kinematics run on the robot (episode), not in the simulator.
    "sim/tool_use/executor.py": "robot_handover.episode.tool_use.executor",
    "sim/tool_use/kinematics.py": "robot_handover.episode.tool_use.kinematics",
}


def _imports(path: Path) -> list[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("robot_handover."):
            out.append(node.module)
        elif isinstance(node, ast.Import):
            out.extend(a.name for a in node.names if a.name.startswith("robot_handover."))
    return out


def _layer_of(module: str) -> tuple[str, float] | None:
    parts = module.split(".")
    if len(parts) < 2 or parts[1] not in LAYERS:
        return None
    return parts[1], LAYERS[parts[1]]


def _violations() -> list[str]:
    bad = []
    for path in sorted(SRC.rglob("*.py")):
        rel = path.relative_to(SRC)
        own = rel.parts[0].removesuffix(".py")
        if own not in LAYERS:
            continue
        for mod in _imports(path):
            target = _layer_of(mod)
            if target is None:
                continue
            name, layer = target
            if layer > LAYERS[own] and (own, name) not in ALLOWED and RE_EXPORTS.get(str(rel)) != mod:
                bad.append(f"{rel} ({own}, layer {LAYERS[own]}) imports {mod} (layer {layer})")
    return bad


def test_no_lower_layer_imports_a_higher_one() -> None:
    bad = _violations()
    assert not bad, "layer rule broken:\n" + "\n".join(bad)


@pytest.mark.parametrize("rel", sorted(RE_EXPORTS))
def test_the_old_homes_only_re_export(rel: str) -> None:
    """A kept old path holds a docstring and imports of its new home, nothing else."""
    tree = ast.parse((SRC / rel).read_text())
    body = tree.body[1:] if isinstance(tree.body[0], ast.Expr) else tree.body
    assert body and all(isinstance(n, ast.ImportFrom) and n.module == RE_EXPORTS[rel] for n in body), rel


#: The receiver (a measuring instrument of the robot) and the robot layers it must not know:
#: the proxy's behaviours, the person, and the two cells that host them (their hands' rules
#: run there). ``sim/transfer_bench.py`` is a bench of the robot's release and may use it.
RECEIVER_MODULES = ["sim/receiver.py", "sim/cell.py", "sim/person_cell.py",
                    *sorted(str(p.relative_to(SRC)) for p in (SRC / "sim" / "person").glob("*.py"))]
ROBOT_LAYERS = ("robot_handover.planning", "robot_handover.control", "robot_handover.episode")


def _module_files(module: str) -> list[str]:
    """The source files Python runs to import ``module``: each enclosing package's
    ``__init__.py`` and the module itself (relative to ``SRC``)."""
    parts = module.split(".")[1:]
    out = []
    for k in range(1, len(parts) + 1):
        path = SRC.joinpath(*parts[:k])
        for cand in (path / "__init__.py", path.with_suffix(".py")):
            if cand.is_file():
                out.append(str(cand.relative_to(SRC)))
    return out


def _robot_imports(rel: str, layers: tuple[str, ...] = ROBOT_LAYERS) -> list[str]:
    """Every import of ``layers`` (default: the robot's) reached from ``rel``, followed transitively."""
    seen, todo, bad = set(), [rel], []
    while todo:
        cur = todo.pop()
        if cur in seen:
            continue
        seen.add(cur)
        for mod in _imports(SRC / cur):
            if mod.startswith(layers):
                bad.append(f"{cur} imports {mod}")
                continue
            todo.extend(_module_files(mod))
    return bad


@pytest.mark.parametrize("rel", RECEIVER_MODULES)
def test_the_receiver_does_not_import_the_robot(rel: str) -> None:
    """The receiver's code never imports the robot's planning, control or episode, directly
    or through another module of the package (followed transitively, packages included)."""
    bad = _robot_imports(rel)
    assert not bad, f"{rel} reaches the robot's layers:\n" + "\n".join(bad)


def test_the_receiver_modules_are_found() -> None:
    for rel in ("sim/receiver.py", "sim/cell.py", "sim/person_cell.py", "sim/person/behaviour.py",
                "sim/person/proxy_grasp.py", "sim/person/physical_hand.py"):
        assert rel in RECEIVER_MODULES and (SRC / rel).is_file(), rel


def test_the_transitive_check_sees_an_indirect_import() -> None:
    """The check follows imports: the release bench reaches control (allowed there, but the
    check must see it), and a module that imports the cell inherits the cell's imports."""
    assert any("robot_handover.control" in b for b in _robot_imports("sim/transfer_bench.py"))
    assert "sim/person/proxy_grasp.py" in _module_files("robot_handover.sim.person.proxy_grasp")
    assert "sim/person/__init__.py" in _module_files("robot_handover.sim.person.proxy_grasp")


@pytest.mark.parametrize("module", ["robot_handover.episode.runner", "robot_handover.planning.planner"])
def test_the_episode_and_planning_do_not_import_the_simulator(module: str) -> None:
    path = SRC.joinpath(*module.split(".")[1:]).with_suffix(".py")
    assert not [m for m in _imports(path) if m.startswith("robot_handover.sim")]


#: Paper 004's tool use on the robot: it knows the cell only through the protocol of
#: ``robot.tool_use`` (the simulated cell is made and passed in by ``eval``/``cli``).
EPISODE_TOOL_USE = sorted(str(p.relative_to(SRC)) for p in (SRC / "episode" / "tool_use").glob("*.py"))


def test_the_episode_tool_use_modules_are_found() -> None:
    for rel in ("episode/tool_use/executor.py", "episode/tool_use/kinematics.py", "episode/tool_use/motion.py"):
        assert rel in EPISODE_TOOL_USE, rel


@pytest.mark.parametrize("rel", EPISODE_TOOL_USE)
def test_the_episode_tool_use_does_not_import_the_simulator(rel: str) -> None:
    """Followed transitively (packages included): no module reached imports ``sim``."""
    bad = _robot_imports(rel, ("robot_handover.sim",))
    assert not bad, f"{rel} reaches the simulator:\n" + "\n".join(bad)


def test_the_simulator_check_sees_an_import() -> None:
    """The study that makes the simulated cell reaches ``sim`` (the check must see it)."""
    assert _robot_imports("eval/studies/tool_use_study.py", ("robot_handover.sim",))
