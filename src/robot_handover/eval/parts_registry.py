"""Names for the replaceable parts of an episode: transports, releases, receivers, locators.

Each entry builds a fresh object from the scenario configuration. Optional parts
import lazily, so a missing extra only fails when that part is asked for.

This is the one list of each kind's names: the command line's options and help, the
presets, the studies and the benchmark's part configurations read them from here
(:data:`REGISTRIES`). Where a part's own module keeps the variants next to its protocol
the names derive from it: the DMP transports from the settings of
:data:`robot_handover.control.coupling.SETTINGS`, the perturbed receivers from
:data:`robot_handover.sim.behaviours_perturbed.SCENARIOS`, the strategies from
:data:`robot_handover.planning.strategy_names.STRATEGIES`.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Callable

from robot_handover.control import coupling
from robot_handover.control.parts import MinJerkTransport, ThresholdRelease
from robot_handover.errors import ConfigError, UnknownNameError
from robot_handover.planning.strategy_names import STRATEGIES, TASK_ORIENTED_STRATEGIES
from robot_handover.sim import behaviours_perturbed
from robot_handover.sim import receiver as rx


def _dmp(setting: str) -> Callable:
    def make(cfg):
        from robot_handover.control.dmp_transport import DMPTransport, DMPTransportConfig

        # The hand is stale after three tracker frames past the tracker's own latency (a
        # fixed 0.1 s would hold the arm on every dropout of a tracker 50 ms late).
        latency = float(cfg.options.get("hand_latency_s", SIM_HAND_LATENCY_S)) if cfg.hand_tracker == "sim" else 0.0
        return DMPTransport(DMPTransportConfig(setting=setting, dt_s=cfg.cell.scene.timestep_s,
                                               hand_timeout_s=0.1 + latency))

    return make


def dmp_transport_name(setting: str) -> str:
    """The transport name of the DMP setting ``setting`` of 002 Table 1 ("R2" -> "dmp-r2")."""
    return f"dmp-{setting.lower()}"


TRANSPORTS: dict[str, Callable] = {
    "minjerk": lambda cfg: MinJerkTransport(),
    **{dmp_transport_name(setting): _dmp(setting) for setting in coupling.SETTINGS},
}


def _grip_force(params: str, sensing: str, actuation: str = "force", load_rate_guard: bool = True) -> Callable:
    def make(cfg):
        from robot_handover.control import grip_actuation as ga
        from robot_handover.control.load_estimation import WristForceLoadEstimator
        from robot_handover.control.release import GripForceRelease, GripForceReleaseConfig

        grip = GripForceReleaseConfig.human() if params == "human" else GripForceReleaseConfig.experiment()
        grip = replace(grip, load_rate_guard=load_rate_guard)
        if sensing == "wrist":
            load = WristForceLoadEstimator()
        elif sensing == "joint-torque":
            load = _joint_torque_estimator(cfg)
        else:
            raise UnknownNameError(f"load sensing {sensing!r} is not available in the cell; use 'wrist' or 'joint-torque'")
        if actuation == "force":
            return GripForceRelease(grip, load, ga.ForceGripActuator())
        dt = cfg.cell.scene.timestep_s
        return GripForceRelease(grip, load, ga.ForceTrackingPositionActuator(ga.ForceTrackingPositionConfig(dt_s=dt)))

    return make


def _joint_torque_estimator(cfg):
    """003 eq 2 on the UR5e's shoulder-lift joint (its motor current is the torque reading of
    a UR arm without a wrist sensor): the lever arm is taken at the transfer's pose by the
    estimator's tare, see :class:`JointTorqueLoadEstimator`."""
    from robot_handover.control.load_estimation import JointTorqueLoadConfig, JointTorqueLoadEstimator

    return JointTorqueLoadEstimator(JointTorqueLoadConfig(joint_index=1, lever_arm_m=0.55, cutoff_hz=10.0,
                                                          saturation_nm=150.0))


def _baseline(kind: str) -> Callable:
    def make(cfg):
        from robot_handover.control import release_baselines as rb
        from robot_handover.control.grip_actuation import ForceGripActuator

        if kind == "timer":
            return rb.TimerRelease(ForceGripActuator())
        if kind == "force-threshold":
            return rb.ForceThresholdRelease(ForceGripActuator())
        raise KeyError(kind)

    return make


RELEASES: dict[str, Callable] = {
    "threshold": lambda cfg: ThresholdRelease(),
    "grip-force": _grip_force("human", "wrist"),
    "grip-force-experiment": _grip_force("experiment", "wrist"),
    # 003 on the cell's 2F-85: the grip follows the load through the finger position.
    "grip-force-compliant": _grip_force("human", "wrist", "position"),
    "grip-force-compliant-joint-torque": _grip_force("human", "joint-torque", "position"),
    # The same with 003's acceleration guard alone (no load-rate guard): lets go on a knock
    # the stiff arm does not feel as an acceleration (the ``bump`` scenario).
    "grip-force-compliant-accel-guard-only": _grip_force("human", "wrist", "position", load_rate_guard=False),
    "timer": _baseline("timer"),
    "force-threshold": _baseline("force-threshold"),
}
def _shown_handover(cfg) -> Callable:
    """002's predetermined handover location as the experimenters show it to a participant:
    where the robot's rule puts the handover for the participant's resting palm (the robot
    at the world origin on the table), ``planning.handle_first.handover_point``."""
    import numpy as np

    from robot_handover.planning.handle_first import handover_point

    h = cfg.cell.scene.table_height_m
    base = np.array([0.0, 0.0, h])
    return lambda p_world_palm_rest: handover_point(base, p_world_palm_rest, h, cfg.episode.handover)


def _perturbed(name: str) -> Callable:
    def make(cfg):
        from robot_handover.sim.behaviours_perturbed import make_behaviour

        # 002's participants reach for the location the protocol fixed and showed them
        # (the robot stood there in their training), not for one of their own.
        return rx.StartOnLift(make_behaviour(name), shown_handover=_shown_handover(cfg))

    return make


RECEIVERS: dict[str, Callable] = {
    "reach-grasp-pull": lambda cfg: rx.ReachGraspPull(),
    # 001's protocol: the receiver asks with an open palm once the tool is lifted, then reaches
    # as soon as the robot carries it toward them.
    "gesture": lambda cfg: rx.ReachGraspPull(rx.ReachGraspPullConfig(gesture=True)),
    # The same receiver resting its open hand on the handle for 1-1.5 s before it closes: the
    # robot holds the tool presented, the hand at the handle, and nobody takes the load yet
    # (the window the ``bump`` scenario knocks the tool in).
    "gesture-hesitates": lambda cfg: rx.ReachGraspPull(rx.ReachGraspPullConfig(gesture=True,
                                                                               close_delay_s=(1.0, 1.5))),
    **{name: _perturbed(name) for name in behaviours_perturbed.SCENARIOS},
}

#: Receivers whose proxy behaviour is a plain take: with the physical hand they mean the
#: person's ``typical`` profile.
PLAIN_TAKE_RECEIVERS: tuple[str, ...] = ("gesture", "reach-grasp-pull")


def _handle_first(cfg):
    from robot_handover.planning.planner import HandleFirstPlanner

    return HandleFirstPlanner(cfg.episode.grasp)


def _strategy(name: str) -> Callable:
    """A strategy of :mod:`robot_handover.planning.strategies`; the scenario option
    ``manipulandum`` (a 4x4 nested list, ``T_world_manipulandum``) gives the manipulandum
    pose of level III."""

    def make(cfg):
        from robot_handover.planning.strategies import make_strategy

        return make_strategy(name, cfg.options.get("manipulandum"))

    return make


def _auto_fallback(cfg):
    """``auto`` (000's task-oriented plan with 001's hazard rule), else ``safe`` (001), else
    handle first: a tool pose or receiver for which no task-oriented presentation can be
    reached is still handed over (see :mod:`robot_handover.planning.fallback`)."""
    from robot_handover.planning.fallback import FallbackPlanner

    return FallbackPlanner((_strategy("auto")(cfg), _strategy("safe")(cfg), _handle_first(cfg)))


#: Handover planners (strategies). Each builds a fresh ``HandoverPlanner``.
PLANNERS: dict[str, Callable] = {
    "handle-first": _handle_first,
    **{name: _strategy(name) for name in STRATEGIES},
    "auto-fallback": _auto_fallback,
}

#: Planners that plan without the receiver's task (a ``--task`` given to them is refused).
PLANNERS_WITHOUT_TASK: tuple[str, ...] = ("handle-first",)
#: Planners that read the receiver's task.
TASK_PLANNERS: tuple[str, ...] = tuple(n for n in PLANNERS if n not in PLANNERS_WITHOUT_TASK)
#: Planners that cannot plan without a task (000's task orientation, first in ``auto-fallback``):
#: a scenario without one runs 001's ``safe`` strategy instead.
TASK_REQUIRED_PLANNERS: tuple[str, ...] = (*TASK_ORIENTED_STRATEGIES, "auto-fallback")


def _ground_truth(cfg):
    from robot_handover.sim.truth import GroundTruthLocator

    return GroundTruthLocator()


def _rgbd(cfg):
    from robot_handover.sim.truth import rgbd_locator

    return rgbd_locator(cfg.cell)


LOCATORS: dict[str, Callable] = {
    "truth": _ground_truth,
    "rgbd": _rgbd,
}


#: The simulated hand tracker's defaults for the cell's camera at ~1 m from the hand: keypoint
#: noise 5 mm (MediaPipe landmarks lifted with a consumer depth camera: 3-10 mm at 1 m),
#: 50 ms latency (a 30 Hz frame's exposure and transfer plus ~20 ms of inference on a CPU),
#: 5 % of frames without a detection (motion blur, the hand turning edge-on).
SIM_HAND_NOISE_M = 0.005
SIM_HAND_LATENCY_S = 0.05
SIM_HAND_DROPOUT = 0.05


def _sim_hand(cfg):
    from robot_handover.perception.hand_backends import SimHandConfig, SimHandTracker

    o = cfg.options
    return SimHandTracker(SimHandConfig(noise_m=float(o.get("hand_noise_m", SIM_HAND_NOISE_M)),
                                        latency_s=float(o.get("hand_latency_s", SIM_HAND_LATENCY_S)),
                                        dropout=float(o.get("hand_dropout", SIM_HAND_DROPOUT)),
                                        seed=int(cfg.seed) * 7919 + 17,
                                        blackout_s=None if o.get("hand_blackout_s") is None
                                        else tuple(float(x) for x in o["hand_blackout_s"])))


#: Where the episode's view of the receiver's hand comes from: "truth" the cell's exact
#: keypoints every tick, "sim" the simulated tracker (noise, latency, dropouts, 30 Hz).
HAND_TRACKERS: dict[str, Callable] = {
    "truth": lambda cfg: None,
    "sim": _sim_hand,
}


#: Every registry above by the kind of part it names (the errors and the CLI's help use the kind).
REGISTRIES: dict[str, dict[str, Callable]] = {
    "transport": TRANSPORTS,
    "release": RELEASES,
    "receiver behaviour": RECEIVERS,
    "planner": PLANNERS,
    "perception": LOCATORS,
    "hand tracker": HAND_TRACKERS,
}


def register_part(kind: str, name: str, factory: Callable, *, replace: bool = False) -> None:
    """Add a part of ``kind`` (a key of :data:`REGISTRIES`) under ``name``, so that a scenario
    selects it by name like a shipped one (``ScenarioConfig(release=name)``).

    Args:
        factory: ``factory(cfg) -> part``, called once per episode with the resolved
            :class:`~robot_handover.eval.scenarios.ScenarioConfig`; it must build a fresh object
            (a part keeps per-episode state).
        replace: allow ``name`` to replace a part already registered (a shipped one included).

    The record keeps the name only: a record of such an episode replays where the same name
    is registered again.

    Raises:
        UnknownNameError: an unknown ``kind`` (the known kinds are listed).
        ConfigError (a ValueError): a name that is empty or holds whitespace or a comma (it
            would not survive the command line), a factory that is not callable, or a name
            already registered without ``replace``.
    """
    if kind not in REGISTRIES:
        raise UnknownNameError(f"unknown part kind {kind!r}; known: {sorted(REGISTRIES)}")
    if not isinstance(name, str) or not name or any(c.isspace() or c == "," for c in name):
        raise ConfigError(f"a {kind} name must be a non-empty string without whitespace or commas, got {name!r}")
    if not callable(factory):
        raise ConfigError(f"the factory for {kind} {name!r} must be callable (cfg -> part), got {factory!r}")
    table = REGISTRIES[kind]
    if name in table and not replace:
        raise ConfigError(f"{kind} {name!r} is already registered; pass replace=True to replace it")
    table[name] = factory


def register_transport(name: str, factory: Callable, *, replace: bool = False) -> None:
    """:func:`register_part` for a :class:`~robot_handover.control.parts.TransportController`."""
    register_part("transport", name, factory, replace=replace)


def register_release(name: str, factory: Callable, *, replace: bool = False) -> None:
    """:func:`register_part` for a :class:`~robot_handover.control.parts.ReleasePolicy`."""
    register_part("release", name, factory, replace=replace)


def _make(kind: str, name: str, cfg):
    table = REGISTRIES[kind]
    if name not in table:
        raise UnknownNameError(f"unknown {kind} {name!r}; known: {sorted(table)}")
    return table[name](cfg)


def make_transport(name: str, cfg):
    return _make("transport", name, cfg)


def make_release(name: str, cfg):
    return _make("release", name, cfg)


def make_receiver(name: str, cfg):
    return _make("receiver behaviour", name, cfg)


def make_planner(name: str, cfg):
    return _make("planner", name, cfg)


def make_locator(name: str, cfg):
    return _make("perception", name, cfg)


def make_hand_tracker(name: str, cfg):
    return _make("hand tracker", name, cfg)
