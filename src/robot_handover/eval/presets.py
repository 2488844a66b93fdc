"""The presets: the parts and the pace of the whole chain (:func:`full_system`, the
default) and of what the default ran before (:func:`baseline`), by name (:data:`PRESETS`)."""

from __future__ import annotations

from dataclasses import replace
from typing import Callable

from robot_handover.control.speed_separation import SpeedSeparationConfig
from robot_handover.episode.runner import EpisodeConfig
from robot_handover.errors import UnknownNameError
from robot_handover.eval.scenario_config import ScenarioConfig


#: The episode pace of the full system: fast away from the person (joint moves on S-curves
#: at 2.4 rad/s peak, the turn into the delivery orientation and the move home after the
#: retreat at 3.0 rad/s, all below the UR5e's pi rad/s; the lift at 0.3 m/s), ISO/TS
#: 15066's speed-and-separation rule toward the hand (its power-and-force limit for the hand,
#: 0.68 m/s relative, at contact range), the retreat from the hand at 0.4 m/s; the turn
#: starts during the lift, once the tool clears the table.
FULL_PACE = dict(approach_speed_rad_s=2.4, joint_profile="s-curve", cartesian_speed_m_s=0.2, lift_speed_m_s=0.3,
                 retract_speed_m_s=0.4, turn_speed_rad_s=3.0, turn_while_lifting=True, hand_goal_max_move_m=0.2,
                 home_speed_rad_s=3.0, speed_separation=SpeedSeparationConfig())


def full_system(cfg: ScenarioConfig) -> ScenarioConfig:
    """The whole chain (the default): the RGB-D tool pipeline (re-observing a refused pose),
    the simulated hand tracker, the start on the receiver's open palm (001), the ``auto``
    strategy for the tool's designated task (000/001), the reactive DMP R2 transport (002)
    coupled to the tracked hand, and the load-following release on the cell's gripper (003).
    Where no task-oriented presentation can be reached, the plan falls back to ``safe``, then
    handle first (``auto-fallback``; the record names the strategy that planned)."""
    ep = replace(cfg.episode, task="designated", gesture_start=True, release_tare="carry",
                 **FULL_PACE)
    return replace(cfg, preset="full", perception="rgbd", hand_tracker="sim", receiver="gesture", planner="auto-fallback",
                   transport="dmp-r2", release="grip-force-compliant", episode=ep)


def baseline(cfg: ScenarioConfig) -> ScenarioConfig:
    """What the default ran before the full system: ground-truth tool pose and hand, the
    plain receiver (reaches once the tool is offered), handle first, minimum-jerk carry,
    the load-threshold release, the slower pace, no gesture."""
    pace = {k: getattr(EpisodeConfig(), k) for k in FULL_PACE}  # the full pace's settings back at their defaults
    ep = replace(cfg.episode, **pace)
    ep = replace(ep, task=None, gesture_start=False,
                 approach_speed_rad_s=1.4, cartesian_speed_m_s=0.15, lift_speed_m_s=None, retract_speed_m_s=None,
                 turn_speed_rad_s=1.0,
                 home_speed_rad_s=None, speed_separation=None)
    return replace(cfg, preset="baseline", perception="truth", hand_tracker="truth", receiver="reach-grasp-pull",
                   planner="handle-first", transport="minjerk", release="threshold", episode=ep)


#: Named presets: each maps a configuration to one with that preset's parts and pace.
PRESETS: dict[str, Callable[[ScenarioConfig], ScenarioConfig]] = {"full": full_system, "baseline": baseline}


def apply_preset(cfg: ScenarioConfig, name: str) -> ScenarioConfig:
    """``cfg`` with preset ``name``'s parts; the error lists the known presets."""
    if name not in PRESETS:
        raise UnknownNameError(f"unknown preset {name!r}; known presets: {sorted(PRESETS)}")
    return PRESETS[name](cfg)
