"""One episode of the transport study (:mod:`robot_handover.eval.studies.transport_study`):
a :class:`~robot_handover.control.dmp_transport.DMPTransport` coupled to a receiver
behaviour model (:mod:`robot_handover.sim.behaviours_perturbed`) in a kinematic loop at
the control rate:

* the transport is stepped with a hand observation built from the palm position (all 21
  keypoints on the palm centre, time-stamped now: perfect tracking, like the paper's Vicon);
* the arm follows the commanded TCP pose
  (:mod:`~robot_handover.eval.studies.transport_followers`);
* the palm goes where the behaviour commands (kinematic receiver); the handle is a fixed
  point of the held tool in the TCP frame;
* an episode ends when the hands collide (palm centre within ``contact_m`` of the handle
  centre, the end of phase 3 in §5.3.2) or at ``timeout_s``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import NDArray

from robot_handover.control.coupling import paper_setting
from robot_handover.control.dmp_transport import DMPTransport, DMPTransportConfig
from robot_handover.eval.studies.transport_followers import IdealFollower, IKFollower
from robot_handover.eval.studies.transport_metrics import episode_metrics
from robot_handover.eval.studies.transport_study_config import TransportStudyConfig
from robot_handover.geometry import make_T, R_from_axis_angle
from robot_handover.signals import HandObservation
from robot_handover.sim.behaviours_perturbed import ParticipantTraits, ReceiverSense, make_behaviour

Array = NDArray[np.float64]


@dataclass
class EpisodeTrace:
    """Samples of one episode (N,) or (N, 3), and what it scored."""

    setting: str
    scenario: str
    participant: int
    trial: int
    t: Array
    p_palm: Array
    p_tcp: Array
    p_handle: Array
    hold: Array
    C_t: Array
    g_hand: Array
    p_handle_goal: Array
    t_onset: float
    t_contact: float
    metrics: dict[str, float]


def _hand_obs(t: float, p: Array) -> HandObservation:
    return HandObservation(t, np.broadcast_to(p, (21, 3)), True)


def run_episode(
    setting: str,
    scenario: str,
    rng: np.random.Generator,
    cfg: TransportStudyConfig,
    traits: ParticipantTraits | None = None,
    forcing=None,
    participant: int = 0,
    trial: int = 0,
) -> EpisodeTrace:
    """One transport under one receiver behaviour; returns the trace and its metrics."""
    geo = cfg.geometry
    q_start = np.array(geo.q_start)
    follower = IKFollower(q_start) if cfg.follower == "ik" else None
    T_start = follower.start_pose() if follower is not None else _ideal_start(q_start)
    if follower is None:
        follower = IdealFollower(T_start)
    R_goal = R_from_axis_angle([0, 0, 1], geo.goal_yaw_rad) @ T_start[:3, :3]
    T_goal = make_T(R_goal, geo.p_world_tcp_goal)
    p_tcp_h = np.array(geo.p_tcp_handle)
    g_hand = T_goal[:3, :3] @ p_tcp_h + T_goal[:3, 3]
    tcfg = DMPTransportConfig(**{**asdict(cfg.transport), "setting": setting, "p_tcp_handover_point": tuple(p_tcp_h)})
    transport = DMPTransport(tcfg, paper_setting(setting), forcing=forcing)
    beh = make_behaviour(scenario, traits)
    palm = np.array(geo.p_world_palm_start, float)
    t0 = 0.0
    beh.reset(rng, palm, g_hand, t0)
    transport.reset(T_start, T_goal, t0)
    dt = cfg.dt_s
    T_tcp = T_start
    n_max = int(cfg.timeout_s / dt)
    ts, palms, tcps, handles, holds, cts = [], [], [], [], [], []
    t_contact = math.nan
    holding, in_hand = True, False
    push = np.zeros(3)
    for k in range(1, n_max + 1):
        t = t0 + k * dt
        cmd = transport.step(t, _hand_obs(t, palm), T_goal, f_ext_world_n=push)
        T_tcp = follower.follow(cmd.T_world_tcp_desired, dt)
        handle = T_tcp[:3, :3] @ p_tcp_h + T_tcp[:3, 3]
        rc = beh.command(t, ReceiverSense(t, palm, handle, holding, in_hand))
        palm = np.asarray(rc.p_world_palm_target, float)
        push = np.asarray(rc.push_force_world_n, float)
        ts.append(t)
        palms.append(palm)
        tcps.append(T_tcp[:3, 3].copy())
        handles.append(handle)
        holds.append(cmd.info["hold"])
        cts.append(cmd.info["C_t"])
        if float(np.linalg.norm(palm - handle)) <= cfg.contact_m:
            t_contact = t
            break
    tr = EpisodeTrace(
        setting, scenario, participant, trial, np.array(ts), np.array(palms), np.array(tcps), np.array(handles),
        np.array(holds), np.array(cts), g_hand, g_hand.copy(), float(beh.t_onset), t_contact, {},
    )
    tr.metrics = episode_metrics(tr, cfg.idle_speed_mps)
    return tr


def _ideal_start(q_start: Array) -> Array:
    try:
        return IKFollower(q_start).start_pose()
    except Exception as exc:  # the kinematic model needs the robot assets
        raise RuntimeError(f"cannot compute the start pose from the robot model: {exc}") from exc
