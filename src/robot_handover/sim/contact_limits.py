"""Robot-person contacts measured against the ISO/TS 15066 body model: per body region the
contact force and an upper bound of the pressure, for the episode record and its safety
check.

Limits (ISO/TS 15066:2016, Annex A, Table A.2; the hand regions take the lower of the
dominant and the non-dominant hand's values, since either hand may receive):

===================  =============================  ================  ===================
region               body model entries              force (N)         pressure (N/cm^2)
===================  =============================  ================  ===================
finger_pad           pad of the index finger         140               270 (ND; D: 300)
finger_joint         end joint of the index finger   140               220 (ND; D: 280)
thenar               thenar eminence                 140               200
palm                 palm                            140               260
hand_back            back of the hand                140               190 (ND; D: 200)
forearm              lower arm                       160               180
chest                sternum                         140               120
===================  =============================  ================  ===================

The values are quasi-static limits (a contact that lasts, or clamps). A transient contact
(shorter than :data:`TRANSIENT_MAX_S`, the body part free to recoil) may reach
:data:`TRANSIENT_FACTOR` times them (Annex A.3).

Pressure: the simulator's contacts are points, not areas, so the pressure is bounded from
above as the region's contact force over :data:`PRESSURE_AREA_CM2` (the standard's
pressures are values averaged over 1 cm^2: a force spread over more than that presses
less). A contact over either limit is a failure of its own (``contact_over_limit``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

#: A contact shorter than this is transient (ISO/TS 15066 §5.5.5.4: up to 0.5 s) [s].
TRANSIENT_MAX_S = 0.5
#: Transient limits over quasi-static ones (ISO/TS 15066 Annex A.3.2).
TRANSIENT_FACTOR = 2.0
#: The area the contact force is spread over for the pressure bound [cm^2].
PRESSURE_AREA_CM2 = 1.0
#: A contact that breaks off for less than this and touches again is the same contact (a
#: hand chattering on a gripper edge) [s]; its duration runs on through the gap.
SAME_CONTACT_GAP_S = 0.05


@dataclass(frozen=True)
class RegionLimit:
    """Quasi-static limits of one body region: force [N], pressure [N/cm^2]."""

    force_n: float
    pressure_n_cm2: float


#: ISO/TS 15066 Table A.2 (see the module docstring).
REGION_LIMITS: dict[str, RegionLimit] = {
    "finger_pad": RegionLimit(140.0, 270.0),
    "finger_joint": RegionLimit(140.0, 220.0),
    "thenar": RegionLimit(140.0, 200.0),
    "palm": RegionLimit(140.0, 260.0),
    "hand_back": RegionLimit(140.0, 190.0),
    "forearm": RegionLimit(160.0, 180.0),
    "chest": RegionLimit(140.0, 120.0),
}


def region_of_body(name: str) -> str:
    """The body region of a receiver body named ``name`` (the proxy's ``receiver/...``
    bodies and the articulated hand's Shadow-hand bodies): a finger's distal segment is
    its pad, the other finger segments its joints, the thumb's base the thenar eminence;
    anything unknown counts as the back of the hand (the lowest hand limit)."""
    n = name.lower().rsplit("/", 1)[-1].rsplit(":", 1)[-1]
    if "torso" in n or "chest" in n:
        return "chest"
    if "forearm" in n or "wrist" in n:
        return "forearm"
    if n in ("hand", "palm") or "palm" in n or "metacarpal" in n:
        return "palm"
    if n.startswith("thumb1") or "thbase" in n or "thproximal" in n:
        return "thenar"
    if n.endswith("3") or "distal" in n:
        return "finger_pad"
    if n[-1:] in ("1", "2") or any(s in n for s in ("proximal", "middle", "knuckle", "hub")):
        return "finger_joint"
    return "hand_back"


@dataclass
class ContactTally:
    """Robot-receiver contacts over an episode, fed once per control tick.

    Attributes (read after the episode): ``count`` contact events (runs of ticks with a
    contact, gaps under :data:`SAME_CONTACT_GAP_S` bridged), ``duration_s`` the time in
    contact [s], ``peak_force_n`` / ``peak_pressure_n_cm2``
    per region, ``over_limit`` the first reading above its limit (a reason) or "".
    """

    count: int = 0
    duration_s: float = 0.0
    peak_force_n: dict[str, float] = field(default_factory=dict)
    peak_pressure_n_cm2: dict[str, float] = field(default_factory=dict)
    over_limit: str = ""
    _run_s: float = 0.0
    _gap_s: float = float("inf")

    def update(self, t: float, dt: float, force_by_region: dict[str, float]) -> str:
        """One tick at ``t`` [s] of length ``dt`` [s] with the contact normal force summed
        per region ``force_by_region`` [N] (empty: no contact). Returns a reason when a
        reading exceeds its limit this tick (the first one is kept in ``over_limit``)."""
        touching = any(f > 0.0 for f in force_by_region.values())
        if not touching:
            self._gap_s += dt
            if self._gap_s < SAME_CONTACT_GAP_S:
                self._run_s += dt
            return ""
        if self._gap_s >= SAME_CONTACT_GAP_S:
            self.count += 1
            self._run_s = 0.0
        self._gap_s = 0.0
        self._run_s += dt
        self.duration_s += dt
        factor = TRANSIENT_FACTOR if self._run_s < TRANSIENT_MAX_S else 1.0
        why = ""
        for region, f in force_by_region.items():
            p = f / PRESSURE_AREA_CM2
            self.peak_force_n[region] = max(self.peak_force_n.get(region, 0.0), f)
            self.peak_pressure_n_cm2[region] = max(self.peak_pressure_n_cm2.get(region, 0.0), p)
            lim = REGION_LIMITS[region]
            kind = "transient" if factor > 1.0 else "quasi-static"
            if not why and f > factor * lim.force_n:
                why = (f"{f:.0f} N on the receiver's {region} at t = {t:.3f} s exceeds the {kind} limit "
                       f"{factor * lim.force_n:.0f} N (ISO/TS 15066)")
            elif not why and p > factor * lim.pressure_n_cm2:
                why = (f"{p:.0f} N/cm^2 on the receiver's {region} at t = {t:.3f} s exceeds the {kind} limit "
                       f"{factor * lim.pressure_n_cm2:.0f} N/cm^2 (ISO/TS 15066)")
        if why and not self.over_limit:
            self.over_limit = why
        return why

    def summary(self) -> dict[str, float]:
        """The record's figures: count, duration [s], the peak force [N] and pressure
        bound [N/cm^2] over all regions and per region, and their share of the region's
        quasi-static limit."""
        out = {"robot_receiver_contacts": float(self.count), "robot_receiver_contact_s": self.duration_s,
               "robot_receiver_contact_peak_n": max(self.peak_force_n.values(), default=0.0),
               "robot_receiver_contact_peak_pressure_n_cm2": max(self.peak_pressure_n_cm2.values(), default=0.0)}
        share = 0.0
        for region, f in self.peak_force_n.items():
            out[f"contact_peak_n_{region}"] = f
            lim = REGION_LIMITS[region]
            share = max(share, f / lim.force_n, self.peak_pressure_n_cm2[region] / lim.pressure_n_cm2)
        out["robot_receiver_contact_limit_share"] = share
        return out
