"""Receiver profiles: who takes the tool, drawn from documented distributions.

Hand length (distal wrist crease to the tip of the middle finger) of adults: British
adults aged 19-65, men 5th / 50th / 95th percentile 173 / 189 / 205 mm (SD 10 mm), women
159 / 174 / 189 mm (SD 9 mm) (Pheasant S., Haslegrave C. M., *Bodyspace: Anthropometry,
Ergonomics and the Design of Work*, 3rd ed., CRC Press 2006, hand dimensions). A profile's
hand length must lie between the women's 5th and the men's 95th percentile
(:data:`HAND_LENGTH_RANGE_M`); a drawn person is a man or a woman with equal probability
and a normal hand length of that sex, redrawn until it lies in that range.

Handedness: 10.6 % of people are left-handed (Papadatou-Pastou et al. 2020, *Psychol.
Bull.* 146: 481-524, meta-analysis of 2 396 170 people); a drawn person takes the tool with
the dominant hand.

Timing: reaction to the presented object 0.2-0.5 s and reach 1.1-1.6 s (the values of the
cell's proxy receiver; human reaches to an object at arm's length take ~1 s, Flash & Hogan
1985 minimum-jerk fits); the hand closes in 0.3-0.5 s; the load rises to the tool's weight
in 0.4-0.6 s (paper 003 §II-B: "~0.5 s"), then the pull grows by 0.3-0.7 tool weights per
second, up and toward the body.

Where on the handle: on its free part (away from the giver's hand), at a fraction of that
free part drawn around its middle (normal, SD 0.15 of it); the palm turned about the handle
by a normal angle (SD 12 deg); the resting hand's height varies by +-4 cm.

Behaviours that matter for safety (:data:`BEHAVIOURS`): ``takes`` (the plain take),
``hesitates`` (stops half-way for 0.5-1.5 s), ``withdraws`` (pulls back before grasping,
then reaches again after 0.8-1.5 s), ``wrong-end`` (reaches for the tool's functional end),
``lets-go`` (grasps, takes part of the load, then opens the hand).
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

import numpy as np

#: Documented range of adult hand lengths [m]: women's 5th to men's 95th percentile.
HAND_LENGTH_RANGE_M = (0.159, 0.205)
#: (mean, SD) of hand length [m] by sex.
HAND_LENGTH_BY_SEX_M = {"woman": (0.174, 0.009), "man": (0.189, 0.010)}
LEFT_HANDED_SHARE = 0.106
BEHAVIOURS = ("takes", "hesitates", "withdraws", "wrong-end", "lets-go")
SIDES = ("right", "left")


@dataclass(frozen=True)
class PersonProfile:
    """One receiver.

    Attributes:
        name: the profile's name. hand_length_m: [m], within ``HAND_LENGTH_RANGE_M``.
        side: the hand that takes ("right" or "left"). behaviour: one of ``BEHAVIOURS``.
        grasp_fraction: where on the free part of the handle the palm centre goes, 0 = as
            close to the butt as the hand fits, 1 = as close to the giver as it fits [-].
        palm_roll_rad: the palm turned about the handle's axis from the person's rule [rad].
        rest_dz_m: resting hand's height offset [m].
        reaction_s, reach_s, close_s, rise_s: reaction, reach, closing and load-rise times [s].
        pull_rate_weights_per_s: growth of the pull after the rise [1/s].
        pause_s: the hesitation's or the withdrawal's wait [s].
        let_go_after_s: ``lets-go`` opens the hand this long into the take [s].
        gesture_delay_s: a person who asks for the tool (001's open palm) does so this long
            after seeing it lifted [s]; hold_out_m: and holds the open hand this far out
            toward the tool [m] (the simulated proxy receiver's ranges, ``sim.receiver``).
    """

    name: str = "typical"
    hand_length_m: float = 0.181
    side: str = "right"
    behaviour: str = "takes"
    grasp_fraction: float = 0.5
    palm_roll_rad: float = 0.0
    rest_dz_m: float = 0.0
    reaction_s: float = 0.35
    reach_s: float = 1.3
    close_s: float = 0.4
    rise_s: float = 0.5
    pull_rate_weights_per_s: float = 0.5
    pause_s: float = 1.0
    let_go_after_s: float = 0.25
    gesture_delay_s: float = 0.5
    hold_out_m: float = 0.22

    def __post_init__(self) -> None:
        lo, hi = HAND_LENGTH_RANGE_M
        if not (np.isfinite(self.hand_length_m) and lo <= self.hand_length_m <= hi):
            raise ValueError(f"hand length {self.hand_length_m!r} m is outside the documented adult range "
                             f"{lo:.3f}-{hi:.3f} m (women's 5th to men's 95th percentile)")
        if self.side not in SIDES:
            raise ValueError(f"hand side {self.side!r} is not one of {SIDES}")
        if self.behaviour not in BEHAVIOURS:
            raise ValueError(f"behaviour {self.behaviour!r} is not one of {BEHAVIOURS}")
        if not (np.isfinite(self.hold_out_m) and 0.0 <= self.hold_out_m <= 0.4):
            raise ValueError(f"hold_out_m must be within 0-0.4 m, got {self.hold_out_m!r}")
        for f in ("reaction_s", "reach_s", "close_s", "rise_s", "pause_s", "let_go_after_s", "gesture_delay_s"):
            v = getattr(self, f)
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"{f} must be a positive time [s], got {v!r}")


def draw_hand_length(rng: np.random.Generator) -> float:
    """A hand length [m] of a random adult (sex 50/50), within ``HAND_LENGTH_RANGE_M``."""
    mu, sd = HAND_LENGTH_BY_SEX_M["woman" if rng.random() < 0.5 else "man"]
    lo, hi = HAND_LENGTH_RANGE_M
    while True:
        v = float(rng.normal(mu, sd))
        if lo <= v <= hi:
            return v


def draw_profile(rng: np.random.Generator, behaviour: str = "takes", name: str = "typical") -> PersonProfile:
    """A random adult receiver with ``behaviour`` (all other values drawn, see module)."""
    return PersonProfile(
        name=name, hand_length_m=draw_hand_length(rng),
        side="left" if rng.random() < LEFT_HANDED_SHARE else "right", behaviour=behaviour,
        grasp_fraction=float(np.clip(rng.normal(0.5, 0.15), 0.0, 1.0)),
        palm_roll_rad=float(np.deg2rad(rng.normal(0.0, 12.0))), rest_dz_m=float(rng.uniform(-0.04, 0.04)),
        reaction_s=float(rng.uniform(0.2, 0.5)), reach_s=float(rng.uniform(1.1, 1.6)),
        close_s=float(rng.uniform(0.3, 0.5)), rise_s=float(rng.uniform(0.4, 0.6)),
        pull_rate_weights_per_s=float(rng.uniform(0.3, 0.7)), pause_s=float(rng.uniform(0.5, 1.5)),
        let_go_after_s=float(rng.uniform(0.15, 0.4)),
        # Drawn last: the draws before them stay those of a person without them.
        gesture_delay_s=float(rng.uniform(0.3, 0.8)), hold_out_m=float(rng.uniform(0.17, 0.27)))


def _fixed(name: str, behaviour: str = "takes", **kw):
    return lambda rng: replace(draw_profile(rng, behaviour, name), **kw)


#: Named profiles: each draws a person from the distributions and fixes what its name says.
PROFILES = {
    "typical": lambda rng: draw_profile(rng),
    "small-hand": _fixed("small-hand", hand_length_m=HAND_LENGTH_RANGE_M[0]),
    "large-hand": _fixed("large-hand", hand_length_m=HAND_LENGTH_RANGE_M[1]),
    "left-hand": _fixed("left-hand", side="left"),
    "right-hand": _fixed("right-hand", side="right"),
    **{b: _fixed(b, behaviour=b) for b in BEHAVIOURS if b != "takes"},
    # The population: everyone above in the shares of a waiting room (60 % plain takes).
    "population": lambda rng: draw_profile(
        rng, str(rng.choice(BEHAVIOURS, p=[0.6, 0.1, 0.1, 0.1, 0.1])), "population"),
}
#: The proxy receiver's behaviour names that mean a plain take.
ALIASES = {"reach-grasp-pull": "typical"}


def profile_names() -> list[str]:
    return sorted(PROFILES) + sorted(ALIASES)


def make_profile(name: str, rng: np.random.Generator) -> PersonProfile:
    """The profile ``name`` drawn with ``rng``; KeyError listing the valid names."""
    key = ALIASES.get(name, name)
    if key not in PROFILES:
        raise KeyError(f"unknown receiver profile {name!r} for the physical hand; valid: {profile_names()}")
    return PROFILES[key](rng)


def profile_from_dict(data: dict) -> PersonProfile:
    """A profile from its fields (unknown fields are an error naming the valid ones)."""
    names = {f.name for f in fields(PersonProfile)}
    bad = sorted(set(data) - names)
    if bad:
        raise KeyError(f"unknown receiver profile fields {bad}; valid: {sorted(names)}")
    return PersonProfile(**data)
