"""The perturbed-handover study of paper 002 (§5.2, §5.3) for the reactive DMP transport.

Each episode couples a :class:`~robot_handover.control.dmp_transport.DMPTransport` to a
receiver behaviour model (:mod:`robot_handover.sim.behaviours_perturbed`) in a kinematic
loop at the control rate:

* the transport is stepped with a hand observation built from the palm position (all 21
  keypoints on the palm centre, time-stamped now: perfect tracking, like the paper's Vicon);
* the arm follows the commanded TCP pose with one step of the damped-least-squares IK per
  tick (:class:`~robot_handover.kinematics.ik.DampedLeastSquaresIK` on the UR5e + 2F-85
  kinematic model, joint steps limited to the joint speed limits), or ideally
  (``follower="ideal"``: the TCP is where it is commanded);
* the palm goes where the behaviour commands (kinematic receiver); the handle is a fixed
  point of the held tool in the TCP frame;
* an episode ends when the hands collide (palm centre within ``contact_m`` of the handle
  centre, the end of phase 3 in §5.3.2) or at ``timeout_s``.

Why not the full episode (``episode.runner``): that runs perception, grasp and release in
the MuJoCo cell; the paper's metrics concern the transport alone, and 21 x 15 box trials
plus the other scenarios need a loop of a fraction of a second per trial.

Metrics (§5.2, §5.3.2):

* task completion time: from the receiver's motion onset to hand-object contact [s];
* robot idle percentage: share of that interval with the TCP speed below
  ``idle_speed_mps`` (the paper's "V_r ~ 0"; it gives no number, we take 0.01 m/s) [%];
* speed-peak delay: time of the robot's peak speed toward the goal minus the human's [s];
* minimum palm-to-TCP distance [m];
* the three coordination curves: normalised distances against each other, normalised
  distance over time, normalised speed toward the goal over time.

Statistics as the paper's Table 2: mean and 95 % BCa bootstrap interval
(``scipy.stats.bootstrap``) and pairwise Kruskal-Wallis p-values against NR
(``scipy.stats.kruskal``).

The study's parts: its set-up (:mod:`~robot_handover.eval.studies.transport_study_config`),
the arm's followers (:mod:`~robot_handover.eval.studies.transport_followers`), one episode
(:mod:`~robot_handover.eval.studies.transport_episode`), its metrics
(:mod:`~robot_handover.eval.studies.transport_metrics`), the statistics
(:mod:`~robot_handover.eval.studies.transport_stats`) and what is written
(:mod:`~robot_handover.eval.studies.transport_report`); their names are importable from here
too.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Callable

import numpy as np

from robot_handover.control.coupling import paper_setting
from robot_handover.control.dmp_forcing import learn_min_jerk_forcing
from robot_handover.eval.studies.trials import guarded, write_failures
# The study's parts (their names importable from here too).
from robot_handover.eval.studies.transport_episode import EpisodeTrace, run_episode
from robot_handover.eval.studies.transport_followers import IdealFollower, IKFollower, kinematic_model
from robot_handover.eval.studies.transport_metrics import approach_speed, coordination_curves, episode_metrics
from robot_handover.eval.studies.transport_report import (PAPER_TABLE2, config_dict, format_table, plot_coordination,
                                                          write_results)
from robot_handover.eval.studies.transport_stats import kruskal_p, summarize, summary_table
from robot_handover.eval.studies.transport_study_config import StudyGeometry, TransportStudyConfig
from robot_handover.sim.behaviours_perturbed import ParticipantTraits


# -- the study -------------------------------------------------------------------------
def _child_rng(seed: int, *keys: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence([seed, *keys]))


def run_study(cfg: TransportStudyConfig, progress: Callable[[int, int, str], None] | None = None) -> dict:
    """Run every participant x scenario x setting x trial; returns rows, traces to plot and
    the summary table."""
    forcing = learn_min_jerk_forcing(paper_setting("NR").dmp)
    rows: list[dict] = []
    examples: dict[tuple[str, str], EpisodeTrace] = {}
    total = cfg.participants * len(cfg.scenarios) * len(cfg.settings) * cfg.trials_per_setting
    done = 0
    failures: list = []
    for p in range(cfg.participants):
        traits = ParticipantTraits.sample(_child_rng(cfg.seed, p))
        for si, scen in enumerate(cfg.scenarios):
            # The settings in randomised order over the participant's trials (002 §5.3.1).
            order = [s for s in cfg.settings for _ in range(cfg.trials_per_setting)]
            _child_rng(cfg.seed, p, si, 999).shuffle(order)
            counts = {s: 0 for s in cfg.settings}
            for k, setting in enumerate(order):
                rng = _child_rng(cfg.seed, p, si, k)
                tr, fail = guarded(run_episode, setting, scen, rng, cfg, traits, forcing, p, counts[setting])
                counts[setting] += 1
                done += 1
                if fail is not None:
                    # A trial that cannot be set up (or breaks) is recorded with its reason.
                    failures.append(({"participant": p, "scenario": scen, "setting": setting, "order": k}, fail))
                    if progress is not None:
                        progress(done, total, f"participant {p + 1}/{cfg.participants} {scen} {setting} NOT RUN")
                    continue
                rows.append({"participant": p, "scenario": scen, "setting": setting, "trial": tr.trial,
                             "order": k, **tr.metrics})
                if p == 0 and (scen, setting) not in examples:
                    examples[(scen, setting)] = tr
                if progress is not None:
                    progress(done, total, f"participant {p + 1}/{cfg.participants} {scen} {setting}")
    return {"rows": rows, "examples": examples, "table": summary_table(rows, cfg), "failures": failures}


def main_study(cfg: TransportStudyConfig, out_dir: Path, progress=None) -> tuple[dict, dict[str, Path]]:
    """Run and write the study; returns the result and the written paths."""
    t0 = time.perf_counter()
    res = run_study(cfg, progress)
    paths = write_results(res, cfg, out_dir, time.perf_counter() - t0)
    failures_path = write_failures(Path(out_dir) / "trial_failures.json", res["failures"])
    if failures_path is not None:
        paths["trial_failures_json"] = failures_path
    return res, paths
