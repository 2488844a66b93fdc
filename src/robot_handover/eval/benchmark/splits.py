"""Named, versioned benchmark splits: fixed lists of episodes that two people run alike.

A split is a deterministic list of :class:`EpisodeSpec` (tool, seed, receiver
behaviour, receiver placement). Its ``version`` changes whenever the list changes,
and every result row carries ``split@version``, so numbers are compared only
between runs of the same episodes.

========== ======= ==================================================================
split      version episodes
========== ======= ==================================================================
seen       v1      every library tool (``handover tools list``) x seeds 1000-1004
novel      v1      every Workshop Tools folder x seeds 2000-2004 (tools the planners
                   were not written for); ``--tools-dir DIR`` builds ``novel-dir``
                   from any folder of meshes instead (version = hash of the file list)
placement  v1      the screwdriver, receiver palm at rest on the grid
                   :data:`PLACEMENT_X_M` x :data:`PLACEMENT_Y_M` x :data:`PLACEMENT_Z_M`
                   (no per-seed jitter) x seeds 3000-3001
behaviour  v1      the screwdriver x every receiver behaviour of
                   ``eval.parts_registry.RECEIVERS`` x seeds 4000-4004
people     v1      the screwdriver handed to the physical person (``--hand physical``)
                   of every profile in :data:`PEOPLE_PROFILES` x seeds 5000-5004
========== ======= ==================================================================

Palm orientations and the receiver's handedness are not part of the placement grid:
the cell (``sim.cell.CellConfig``) has no setting for either yet — the palm faces
the presented handle by the receiver's own rule and the hand is always the right
one — so a split over them would run identical episodes.

Each spec is combined with a part configuration (:class:`PartConfig`: transport,
release, planner, perception names of ``eval.parts_registry``, and the receiver's hand)
into one episode; the part configurations are listed in :data:`PART_CONFIGS`. The
``people`` split is always the physical person; ``hand=physical`` runs the other splits
with it too, a plain take (and the proxy behaviours that have a person's analogue,
:data:`PERSON_ANALOGUE`) by the person of that profile; the proxy's other motion models
(box, push, stop, straight) have none and are left out of that configuration.
"""

from __future__ import annotations


import hashlib
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Callable

from robot_handover.eval import parts_registry as parts
from robot_handover.eval.scenarios import ScenarioConfig, default_config
from robot_handover.errors import ConfigError, UnknownNameError

#: Palm rest positions of the placement grid: x (along the table, away from the robot
#: base), y (toward the receiver), z (height above the floor; the table top is at
#: 0.75 m) [m]. The grid spans the cell's default rest range (0.50, 0.72, 0.92) +- (0.05,
#: 0.04, 0.04) and beyond it by one step in x and z.
PLACEMENT_X_M: tuple[float, ...] = (0.40, 0.50, 0.60)
PLACEMENT_Y_M: tuple[float, ...] = (0.66, 0.78)
PLACEMENT_Z_M: tuple[float, ...] = (0.84, 0.94, 1.04)


#: (perception per frame, planning per plan) [s] charged to the clock in benchmark episodes.
BENCHMARK_COMPUTE_BUDGET_S: tuple[float, float] = (0.1, 0.5)


@dataclass(frozen=True)
class PartConfig:
    """One configuration of the replaceable parts (names in ``eval.parts_registry``):
    a preset of ``eval.scenarios.PRESETS`` and the parts named to differ from it (None:
    the preset's)."""

    name: str
    preset: str = "full"
    transport: str | None = None
    release: str | None = None
    planner: str | None = None
    perception: str | None = None
    hand_tracker: str | None = None
    hand: str | None = None


#: The person's profile (``sim.person.population.PROFILES``) for a proxy receiver
#: behaviour that has one; the plain takes (``parts_registry.PLAIN_TAKE_RECEIVERS``) are
#: the "typical" person.
PERSON_ANALOGUE: dict[str, str] = {"gesture-hesitates": "hesitates", "withdraw": "withdraws"}
#: The profiles of the ``people`` split: the plain person, the 5th and 95th percentile
#: hands, the left hand, and the behaviours that matter for safety.
PEOPLE_PROFILES: tuple[str, ...] = ("typical", "small-hand", "large-hand", "left-hand", "hesitates", "withdraws",
                                    "wrong-end", "lets-go")


#: The default system (the full chain), the baseline preset, and every part's other
#: choices on the full chain.
PART_CONFIGS: dict[str, PartConfig] = {"default": PartConfig("default"),
                                       "baseline": PartConfig("baseline", preset="baseline")}
_FULL = default_config("demo")
for _kind, _table in (("transport", parts.TRANSPORTS), ("release", parts.RELEASES),
                      ("planner", parts.PLANNERS), ("perception", parts.LOCATORS),
                      ("hand_tracker", parts.HAND_TRACKERS)):
    for _name in _table:
        if _name != getattr(_FULL, _kind):
            PART_CONFIGS[f"{_kind}={_name}"] = replace(PartConfig("default"), name=f"{_kind}={_name}", **{_kind: _name})
#: The full chain handed to the physical person (``--hand physical``) instead of the proxy.
PART_CONFIGS["hand=physical"] = PartConfig("hand=physical", hand="physical")

#: The full chain, the baseline, and each part swapped back to its baseline: the
#: configurations a newcomer's first table compares.
ALTERNATIVES: tuple[str, ...] = ("default", "baseline", "transport=minjerk", "release=threshold",
                                 "planner=handle-first", "perception=truth", "hand_tracker=truth")


def part_configs(spec: str) -> list[PartConfig]:
    """Part configurations from a comma list of names of :data:`PART_CONFIGS`, or
    ``alternatives`` (:data:`ALTERNATIVES`) or ``all``.

    Raises:
        KeyError: an unknown name; the message lists the known ones.
    """
    out: list[PartConfig] = []
    for name in [s.strip() for s in spec.split(",") if s.strip()]:
        names = {"alternatives": list(ALTERNATIVES), "all": list(PART_CONFIGS)}.get(name, [name])
        for n in names:
            if n not in PART_CONFIGS:
                raise UnknownNameError(f"unknown part configuration {n!r}; known: alternatives, all, {', '.join(PART_CONFIGS)}")
            if PART_CONFIGS[n] not in out:
                out.append(PART_CONFIGS[n])
    if not out:
        raise ConfigError(f"no part configuration in {spec!r}; known: alternatives, all, {', '.join(PART_CONFIGS)}")
    return out


@dataclass(frozen=True)
class EpisodeSpec:
    """One episode of a split before the part configuration is chosen.

    Attributes:
        split: split name; version: split version; index: position in the split.
        tool: a ``get_tool`` name or path. seed: the cell seed (tool pose, receiver draws).
        receiver: receiver behaviour name (a person's profile where ``hand`` is physical).
        hand_rest_m: the palm's rest position (3,) [m] with no jitter, or None for the
        cell's seeded default range. hand: the receiver's hand this episode is for
        (``sim.cell.HANDS``), or None for the part configuration's.
    """

    split: str
    version: str
    index: int
    tool: str
    seed: int
    receiver: str = "reach-grasp-pull"
    hand_rest_m: tuple[float, float, float] | None = None
    hand: str | None = None

    @property
    def key(self) -> str:
        """A short id unique within the split."""
        place = "" if self.hand_rest_m is None else "/palm" + "_".join(f"{v:.2f}" for v in self.hand_rest_m)
        return f"{Path(self.tool).name}/{self.receiver}{place}/s{self.seed}"


@dataclass(frozen=True)
class BenchEpisode:
    """A split episode with its part configuration: what one runner task executes."""

    spec: EpisodeSpec
    parts: PartConfig

    @property
    def hand(self) -> str:
        """The receiver's hand: the split's, else the part configuration's, else the proxy."""
        return self.spec.hand or self.parts.hand or "proxy"

    @property
    def applies(self) -> bool:
        """Whether this pair is an episode: a proxy behaviour without a person's analogue
        (:data:`PERSON_ANALOGUE`) is not run with the physical person, and a split that fixes
        its hand (``people``) is not run again by a configuration that only sets the hand."""
        if self.spec.hand is not None:
            return self.parts.hand is None
        return (self.hand != "physical" or self.spec.receiver in parts.PLAIN_TAKE_RECEIVERS
                or self.spec.receiver in PERSON_ANALOGUE)

    @property
    def episode_id(self) -> str:
        return f"{self.spec.split}@{self.spec.version}/{self.parts.name}/{self.spec.key}"

    def scenario(self) -> ScenarioConfig:
        """The resolved scenario configuration of this episode (saved in its result row)."""
        from robot_handover.eval.scenarios import apply_preset

        p = self.parts
        cfg = apply_preset(default_config("demo"), p.preset)
        cell = cfg.cell
        if self.spec.hand_rest_m is not None:
            cell = replace(cell, hand_rest_m=tuple(self.spec.hand_rest_m), hand_rest_range_m=(0.0, 0.0, 0.0))
        named = {k: getattr(p, k) for k in ("transport", "release", "planner", "perception", "hand_tracker")
                 if getattr(p, k) is not None}
        receiver = self.spec.receiver
        if receiver == "reach-grasp-pull" and cfg.episode.gesture_start:
            receiver = "gesture"  # the plain receiver, asking with the open palm the robot waits for
        if self.hand == "physical" and self.spec.hand != "physical":
            receiver = PERSON_ANALOGUE.get(receiver, "typical")
        # A fixed compute budget (the full chain's medians on an idle machine: perception
        # 0.1 s a frame, a plan 0.5 s) instead of measured times, so that a run's rows do not
        # depend on the machine's load or the number of workers.
        ep = replace(cfg.episode, compute_budget_s=BENCHMARK_COMPUTE_BUDGET_S)
        return replace(cfg, name=f"benchmark-{self.spec.split}", tool=self.spec.tool, seed=self.spec.seed,
                       receiver=receiver, cell=cell, episode=ep, hand=self.hand, **named)


@dataclass(frozen=True)
class Split:
    """A named, versioned list of episodes."""

    name: str
    version: str
    description: str
    specs: tuple[EpisodeSpec, ...]

    @property
    def label(self) -> str:
        return f"{self.name}@{self.version}"


def _seen() -> Split:
    from robot_handover.tools.library import library_names

    seeds = range(1000, 1005)
    specs = [(t, s) for t in library_names() for s in seeds]
    return Split("seen", "v1", "library tools x 5 seeds",
                 tuple(EpisodeSpec("seen", "v1", i, t, s) for i, (t, s) in enumerate(specs)))


def _novel() -> Split:
    from robot_handover.tools.loaders import default_workshop_root, workshop_tool_names

    root = default_workshop_root()
    names = workshop_tool_names(root)
    if not names:
        raise FileNotFoundError(f"split 'novel' needs the Workshop Tools data set; no tool folder under {root} "
                                "(set $HANDOVER_WORKSHOP_TOOLS, or use --tools-dir DIR)")
    seeds = range(2000, 2005)
    specs = [(f"workshop:{n}", s) for n in names for s in seeds]
    return Split("novel", "v1", f"Workshop Tools ({len(names)} tools) x 5 seeds",
                 tuple(EpisodeSpec("novel", "v1", i, t, s) for i, (t, s) in enumerate(specs)))


def _placement() -> Split:
    grid = [(x, y, z) for x in PLACEMENT_X_M for y in PLACEMENT_Y_M for z in PLACEMENT_Z_M]
    specs = [(p, s) for p in grid for s in (3000, 3001)]
    return Split("placement", "v1", f"screwdriver, palm rest on a {len(grid)}-point grid x 2 seeds",
                 tuple(EpisodeSpec("placement", "v1", i, "screwdriver", s, hand_rest_m=p)
                       for i, (p, s) in enumerate(specs)))


def _behaviour() -> Split:
    specs = [(r, s) for r in parts.RECEIVERS for s in range(4000, 4005)]
    return Split("behaviour", "v1", f"screwdriver x {len(parts.RECEIVERS)} receiver behaviours x 5 seeds",
                 tuple(EpisodeSpec("behaviour", "v1", i, "screwdriver", s, receiver=r)
                       for i, (r, s) in enumerate(specs)))


def _people() -> Split:
    specs = [(p, s) for p in PEOPLE_PROFILES for s in range(5000, 5005)]
    return Split("people", "v1", f"screwdriver x {len(PEOPLE_PROFILES)} physical-person profiles x 5 seeds",
                 tuple(EpisodeSpec("people", "v1", i, "screwdriver", s, receiver=p, hand="physical")
                       for i, (p, s) in enumerate(specs)))


SPLITS: dict[str, Callable[[], Split]] = {"seen": _seen, "novel": _novel, "placement": _placement,
                                          "behaviour": _behaviour, "people": _people}


def tools_dir_split(folder: str | Path, seeds: tuple[int, ...] = (5000, 5001, 5002, 5003, 5004)) -> Split:
    """A ``novel-dir`` split from any folder: every mesh file (.stl, .obj, .ply) and every
    Workshop Tools folder in it (not recursive) x ``seeds``. Unlabelled meshes go through
    ``get_tool`` as they are (one part; the planners infer the handle).

    Raises:
        FileNotFoundError: the folder does not exist. ValueError: it holds no mesh.
    """
    from robot_handover.tools.loaders import MESH_SUFFIXES, is_workshop_folder

    folder = Path(folder).expanduser().resolve()
    if not folder.is_dir():
        raise FileNotFoundError(f"--tools-dir {folder} is not a folder")
    items = sorted(str(p) for p in folder.iterdir()
                   if (p.is_file() and p.suffix.lower() in MESH_SUFFIXES) or is_workshop_folder(p))
    if not items:
        raise ConfigError(f"--tools-dir {folder} holds no meshes: expected .stl/.obj/.ply files or Workshop Tools "
                         "folders (mesh.ply + Inertia.yaml) directly inside it")
    version = hashlib.sha256("\n".join(Path(i).name for i in items).encode()).hexdigest()[:8]
    specs = [(t, s) for t in items for s in seeds]
    return Split("novel-dir", version, f"{len(items)} meshes from {folder} x {len(seeds)} seeds",
                 tuple(EpisodeSpec("novel-dir", version, i, t, s) for i, (t, s) in enumerate(specs)))


def get_split(name: str) -> Split:
    """The split called ``name`` (optionally ``name@version``).

    Raises:
        KeyError: an unknown split or version; the message lists the known ones.
    """
    base, _, version = name.partition("@")
    if base not in SPLITS:
        raise UnknownNameError(f"unknown split {name!r}; known: {', '.join(SPLITS)} (or --tools-dir DIR)")
    split = SPLITS[base]()
    if version and version != split.version:
        raise UnknownNameError(f"split {base!r} has version {split.version!r} in this release, not {version!r}")
    return split


def splits_from_arg(spec: str) -> list[Split]:
    """Splits from a comma list of names, or ``all``."""
    names = list(SPLITS) if spec.strip() == "all" else [s.strip() for s in spec.split(",") if s.strip()]
    if not names:
        raise ConfigError(f"no split named in {spec!r}; known: {', '.join(SPLITS)}")
    return [get_split(n) for n in names]


def episodes(splits: list[Split], configs: list[PartConfig], subset: int | None = None) -> list[BenchEpisode]:
    """Every (split episode, part configuration) pair, in a fixed order: split, part
    configuration, index. ``subset``: only the first ``subset`` episodes of each split,
    taken evenly spaced over the split's list so every tool / cell is touched before
    any repeats (the rows say so: a subset is not the split's number)."""
    out = []
    for split in splits:
        specs = list(split.specs)
        if subset is not None and subset < len(specs):
            if subset < 1:
                raise ConfigError(f"--subset must be >= 1, got {subset}")
            step = len(specs) / subset
            specs = [specs[int(i * step)] for i in range(subset)]
        for pc in configs:
            out.extend(e for e in (BenchEpisode(s, pc) for s in specs) if e.applies)
    return out


def with_inferred_parts(split: Split, folder: str | Path) -> Split:
    """``split`` with every mesh that has no handle label replaced by a copy under
    ``folder`` carrying a ``<stem>.parts.json`` sidecar: handle and functional parts
    inferred from the shape (``planning.handle_inference.tool_with_inferred_parts``, the
    same inference ``handover plan --infer-parts`` uses). The copy is the mesh cut at the
    plane between the parts (its faces there split, in metres), so that the sidecar's face
    labels are the inference's cut exactly (labels of the original faces had given a CAD
    export's 22 cm triangles whole to one side). The user's folder is not touched; a mesh
    whose handle cannot be inferred is kept as it is (its episodes then end with the
    reason). Workshop folders and labelled meshes are kept."""
    import json

    import numpy as np
    import trimesh

    from robot_handover.planning.handle_inference import tool_with_inferred_parts
    from robot_handover.tools.registry import get_tool

    folder = Path(folder)
    new: dict[str, str] = {}
    for tool in sorted({s.tool for s in split.specs}):
        path = Path(tool)
        if not path.is_file():
            continue
        model = get_tool(tool)
        if model.parts_with_role("handle"):
            continue
        try:
            inferred, _ = tool_with_inferred_parts(model)
        except ValueError:
            continue
        meshes = [p.mesh for p in inferred.parts]
        counts = np.cumsum([0] + [len(m.faces) for m in meshes])
        folder.mkdir(parents=True, exist_ok=True)
        copy = folder / path.name
        trimesh.util.concatenate(meshes).export(copy)
        labels = {p.name: {"faces": list(range(int(counts[i]), int(counts[i + 1]))), "role": p.role}
                  for i, p in enumerate(inferred.parts)}
        (folder / f"{path.stem}.parts.json").write_text(json.dumps(labels))
        new[tool] = str(copy)
    if not new:
        return split
    specs = tuple(replace(s, tool=new.get(s.tool, s.tool)) for s in split.specs)
    return replace(split, specs=specs, description=split.description + f" ({len(new)} with inferred parts)")
