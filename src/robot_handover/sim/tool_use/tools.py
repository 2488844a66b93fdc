"""Procedural candidate objects for tool trials: rakes, pushers, sticks and distractors.

Every object is a union of boxes in its own frame: origin at the foot of the handle on
the table, x along the shaft toward the head, z up, z = 0 the table. Each has a
vertical handle post at the proximal end (tools are presented handle up, paper 004
§III-B), except the distractors marked ``handle=False``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh
from numpy.typing import NDArray

Array = NDArray[np.float64]

#: Shaft and head thickness (height) [m]; the head meets the object's lower part.
BODY_HEIGHT_M = 0.03
#: Handle post: square side [m] and height above the body [m].
POST_SIDE_M = 0.022
POST_HEIGHT_M = 0.10
#: Shaft width of the sticks and rakes [m].
SHAFT_WIDTH_M = 0.02


@dataclass(frozen=True)
class Box:
    """An axis-aligned box in the object's frame: centre (3,) and half sizes (3,) [m]."""

    center: tuple[float, float, float]
    half: tuple[float, float, float]


@dataclass(frozen=True)
class ProceduralTool:
    """A candidate object.

    Attributes:
        name: identifier.
        shape: shape class: "L", "U", "T", "I", or a distractor class ("plate", "E").
        boxes: its parts.
        shaft_length_m: design length of the stick (ground truth of ``l_T``) [m].
        shaft_width_m: design width of the stick (ground truth of ``w_T``) [m].
        mass_kg: mass [kg].
    """

    name: str
    shape: str
    boxes: tuple[Box, ...]
    shaft_length_m: float
    shaft_width_m: float
    mass_kg: float = 0.15

    def mesh(self) -> trimesh.Trimesh:
        """The object's surface in its frame (union of the boxes' surfaces)."""
        parts = []
        for b in self.boxes:
            m = trimesh.creation.box(extents=2.0 * np.asarray(b.half))
            m.apply_translation(b.center)
            parts.append(m)
        return trimesh.util.concatenate(parts)


def _shaft(length: float, width: float) -> Box:
    return Box((length / 2, 0.0, BODY_HEIGHT_M / 2), (length / 2, width / 2, BODY_HEIGHT_M / 2))


def _post() -> Box:
    h = POST_SIDE_M / 2
    return Box((h, 0.0, BODY_HEIGHT_M + POST_HEIGHT_M / 2), (h, h, POST_HEIGHT_M / 2))


def stick(name: str, length: float, width: float = SHAFT_WIDTH_M) -> ProceduralTool:
    """A straight stick (pushes with its side or its tip)."""
    return ProceduralTool(name, "I", (_shaft(length, width), _post()), length, width)


def paddle(name: str, length: float, width: float = 0.10) -> ProceduralTool:
    """A flat paddle: a wide straight plate."""
    return ProceduralTool(name, "I", (_shaft(length, width), _post()), length, width)


def l_hook(name: str, length: float, hook: float = 0.16, side: float = -1.0) -> ProceduralTool:
    """A rake: stick with a hook across its distal end on one side (``side`` = -1 right, +1 left)."""
    t = SHAFT_WIDTH_M
    hb = Box((length - t / 2, side * (hook / 2), BODY_HEIGHT_M / 2), (t / 2, hook / 2 + t / 2, BODY_HEIGHT_M / 2))
    return ProceduralTool(name, "L", (_shaft(length, t), hb, _post()), length - t, t)


def u_pusher(name: str, length: float, inner: float = 0.10, prong: float = 0.08) -> ProceduralTool:
    """A U-pusher: cross bar at the distal end with two prongs pointing forward."""
    t = SHAFT_WIDTH_M
    half_span = inner / 2 + t
    bar = Box((length - t / 2, 0.0, BODY_HEIGHT_M / 2), (t / 2, half_span, BODY_HEIGHT_M / 2))
    prongs = tuple(
        Box((length + prong / 2, s * (inner / 2 + t / 2), BODY_HEIGHT_M / 2), (prong / 2, t / 2, BODY_HEIGHT_M / 2))
        for s in (-1.0, 1.0)
    )
    return ProceduralTool(name, "U", (_shaft(length, t), bar, *prongs, _post()), length - t, t)


def t_pusher(name: str, length: float, bar: float = 0.16) -> ProceduralTool:
    """A T-pusher: a symmetric flat cross bar at the distal end."""
    t = SHAFT_WIDTH_M
    b = Box((length - t / 2, 0.0, BODY_HEIGHT_M / 2), (t / 2, bar / 2, BODY_HEIGHT_M / 2))
    return ProceduralTool(name, "T", (_shaft(length, t), b, _post()), length - t, t)


def plate(name: str, side: float = 0.15) -> ProceduralTool:
    """Distractor: a square plate with a handle at one edge."""
    b = Box((side / 2, 0.0, BODY_HEIGHT_M / 2), (side / 2, side / 2, BODY_HEIGHT_M / 2))
    return ProceduralTool(name, "plate", (b, _post()), side, side)


def e_fork(name: str, length: float, prong: float = 0.09) -> ProceduralTool:
    """Distractor: a three-pronged fork ("E" seen from above)."""
    t = SHAFT_WIDTH_M
    bar = Box((length - t / 2, 0.0, BODY_HEIGHT_M / 2), (t / 2, 0.07, BODY_HEIGHT_M / 2))
    prongs = tuple(
        Box((length + prong / 2, s * 0.06, BODY_HEIGHT_M / 2), (prong / 2, t / 2, BODY_HEIGHT_M / 2))
        for s in (-1.0, 1.0)
    )
    return ProceduralTool(name, "E", (_shaft(length + prong, t), bar, *prongs, _post()), length - t, t)


#: Which shape class serves which skill (ground truth for the study; never used by the choice).
SHAPE_FOR_SKILL: dict[str, str] = {"pull_back": "L", "push_forward": "U", "push_sideways": "I", "channel": "I"}


def random_tool_set(
    rng: np.random.Generator, need_skill: str, need_length_m: float, n: int = 6, max_length_m: float | None = None
) -> list[ProceduralTool]:
    """A seeded candidate set that mixes suitable, too-short and wrong-shape objects.

    Always holds at least one object of the needed shape long enough (``need_length_m``
    plus 7-20 cm, and short of ``max_length_m`` by 3 cm when the arm bounds the usable
    length), one of the needed shape that is too short, and wrong-shape objects, some of
    them long enough; the rest are drawn at random.
    """
    L = need_length_m
    hi = L + 0.20 if max_length_m is None else min(L + 0.20, max_length_m - 0.03)
    lo = min(L + 0.07, 0.5 * (L + hi))
    if not hi > L + 0.02:
        raise ValueError(f"no usable stick length: L={L:.3f} m, L_max={max_length_m} m")
    makers = {
        "L": lambda nm, ln: l_hook(nm, ln, side=float(rng.choice([-1.0, 1.0]))),
        "U": lambda nm, ln: u_pusher(nm, ln),
        "T": lambda nm, ln: t_pusher(nm, ln),
        "I": lambda nm, ln: stick(nm, ln),
        "P": lambda nm, ln: paddle(nm, ln),
        "E": lambda nm, ln: e_fork(nm, ln),
    }
    need = SHAPE_FOR_SKILL[need_skill]
    good_key = need if need != "I" else ("I" if need_skill == "channel" else str(rng.choice(["I", "P"])))
    short = max(0.06, L - float(rng.uniform(0.03, 0.10)))
    out = [
        makers[good_key]("cand_good", float(rng.uniform(lo, hi))),
        makers[need if need != "I" else "I"]("cand_short", short),
    ]
    wrong = [k for k in ("L", "U", "T", "I", "P", "E") if k != need and not (need == "I" and k == "P")]
    if need_skill == "channel":
        wrong.append("P")  # a paddle has the shape but not the width
    for i in range(n - 3):
        k = str(rng.choice(wrong))
        out.append(makers[k](f"cand_wrong{i}", L + float(rng.uniform(0.0, 0.25))))
    out.append(plate("cand_plate"))
    order = rng.permutation(len(out))
    return [out[i] for i in order]


def catalogue() -> dict[str, ProceduralTool]:
    """The named procedural candidates ``handover select`` presents (shape, stick length):
    rakes (L), pushers (U, T), sticks and a paddle (I), and distractors (plate, fork)."""
    tools = [
        l_hook("rake", 0.45),
        l_hook("rake_long", 0.60),
        l_hook("rake_short", 0.15),
        u_pusher("u_pusher", 0.40),
        u_pusher("u_pusher_short", 0.15),
        t_pusher("t_pusher", 0.40),
        stick("stick", 0.45),
        stick("stick_short", 0.15),
        paddle("paddle", 0.40),
        e_fork("fork", 0.35),
        plate("plate"),
    ]
    return {t.name: t for t in tools}
