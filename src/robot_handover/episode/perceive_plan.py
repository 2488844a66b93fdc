"""The episode's first stages: locate the tool (a refused pose re-observed on a new frame),
wait for the receiver's tracked hand, and plan the grasp and the presentation (a grasp
refused on a located pose planned again on a new frame): the :class:`PerceiveAndPlan`
part of :class:`robot_handover.episode.runner.Episode`. Their compute is charged to the
clock."""

from __future__ import annotations

import time

import numpy as np

from robot_handover.episode.failures import EpisodeFailure, Failure
from robot_handover.geometry import angle_between_rotations
from robot_handover.perception.locator import ToolEstimate
from robot_handover.planning.handle_first import palm_centre
from robot_handover.planning.planner import PlanningContext


class PerceiveAndPlan:
    """Perception and planning (methods of :class:`~robot_handover.episode.runner.Episode`,
    which holds the state they use)."""

    def _perceive(self, attempts: int | None = None):
        """Locate the tool; a refused pose is re-observed on a new frame (the camera's next
        frame, ~0.1 s later) up to ``perception_attempts`` times. The computation's wall
        time is charged to the clock."""
        if not self.phases or self.phase != "perceive":
            self._begin("perceive")
        n = self.config.perception_attempts if attempts is None else attempts
        for k in range(n):
            t0 = time.perf_counter()
            est = self.locator.locate(self.cell, self.tool)
            # The pipeline's own compute when it reports it: the simulator rendering the
            # camera image (and the renderer's first set-up) is no cost a real camera, which
            # streams frames anyway, puts on the robot.
            spent = est.info.get("total_s")
            self._charge(float(spent) if isinstance(spent, (int, float)) else time.perf_counter() - t0, "perception")
            if est.ok or k == n - 1:
                break
            self._event("tool_reobserve", attempt=k + 1, reason=est.reason)
            self._wait(0.1)
        info: dict = {k: v for k, v in est.info.items() if isinstance(v, (int, float, str))}
        truth = self.monitor.tool_pose() if self.monitor is not None else None
        if est.ok:
            info["T_world_tool_est"] = np.asarray(est.T_world_tool, float).round(6).tolist()
        if truth is not None and est.ok:
            info["T_world_tool_true"] = np.asarray(truth, float).round(6).tolist()
            info["pose_error_m"] = float(np.linalg.norm(est.T_world_tool[:3, 3] - truth[:3, 3]))
            info["pose_error_deg"] = float(np.degrees(angle_between_rotations(est.T_world_tool[:3, :3], truth[:3, :3])))
        self._event("tool_located", ok=bool(est.ok), **info)
        if not est.ok:
            hint = est.info.get("not_seen_hint")
            raise EpisodeFailure(Failure.PERCEPTION_FAILED, f"{est.reason} ({hint})" if hint else est.reason)
        return est

    def _plan(self, est: ToolEstimate) -> None:
        """Plan from the located tool ``est``: its pose, error bound and equivalent poses."""
        self._begin("plan")
        cfg = self.config
        hand = self._wait_for_hand(cfg.hand_wait_s)
        if not hand.valid:
            raise EpisodeFailure(Failure.RECEIVER_LOST, f"the receiver's hand was not tracked within {cfg.hand_wait_s:.1f} s "
                                                  "at planning time")
        self._palm_at_plan = palm_centre(hand.keypoints_world)
        ctx = PlanningContext(self.tool, np.asarray(est.T_world_tool, float), palm_centre(hand.keypoints_world),
                              None if cfg.handover_point_m is None else np.asarray(cfg.handover_point_m, float),
                              self.table_height_m, self.kin, self.ik, cfg.task,
                              None if cfg.T_world_manipulandum is None else np.asarray(cfg.T_world_manipulandum, float),
                              cfg.handover, getattr(self.cell, "p_world_receiver_body", None),
                              est.error_bound_m, tuple(est.T_world_tool_equivalents))
        t0 = time.perf_counter()
        g, pres = self.planner.plan(ctx)
        wall = time.perf_counter() - t0
        extra = {k: pres.info[k] for k in ("equivalent_pose",) if k in pres.info}
        if "feasible_interval_m" in g.info:
            extra["grasp_s_m"] = float(g.info["s_m"])
            extra["grasp_feasible_interval_m"] = [float(v) for v in g.info["feasible_interval_m"]]
        self._event("planned", wall_s=wall, strategy=pres.strategy, level=pres.level, **extra)
        self._charge(wall, "planning")
        self.grasp, self.present = g, pres
        if not g.feasible:
            raise EpisodeFailure(g.failure, g.reason)
        if not pres.feasible:
            raise EpisodeFailure(pres.failure, pres.reason)
        configure = getattr(self.transport, "configure", None)
        if pres.constraints and configure is not None:
            configure(**pres.constraints)

    def _perceive_and_plan(self) -> None:
        """Locate the tool and plan; a grasp refused on a *located* pose is re-observed on a
        new frame and planned again (up to ``perception_attempts`` frames in all), so that a
        pose error (a shaft's slide along its axis under ICP) does not refuse a grasp the
        true pose allows. A refusal that repeats on every frame stands, and so does one whose
        new frame cannot be located (the failure is the plan's, its detail names the frame's)."""
        n = self.config.perception_attempts
        refused: EpisodeFailure | None = None
        for k in range(n):
            try:
                est = self._perceive(attempts=n - k)
            except EpisodeFailure as lost:
                if refused is None:
                    raise
                # The plan's refusal stands: the new frame meant to check it was not located.
                raise EpisodeFailure(refused.reason, f"{refused.detail} (no new frame located to plan again on: "
                                                     f"{lost.detail})") from None
            try:
                self._plan(est)
                return
            except EpisodeFailure as f:
                located = est.info.get("source") not in (None, "ground_truth")
                if f.reason not in ("grasp_infeasible", "ik_failed") or not located or k == n - 1:
                    raise
                refused = f
                self._event("replan_on_new_frame", attempt=k + 1, reason=f.reason, detail=f.detail)
                self._begin("perceive")
                self._wait(0.1)

    def _wait_for_hand(self, seconds: float):
        """The first valid tracked hand within ``seconds`` [s] (ticking), else the last one."""
        hand = self._observe_hand()
        t_end = self.cell.time() + seconds
        while not hand.valid and self.cell.time() < t_end:
            self._tick()
            hand = self.hand
        return hand
