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

import functools
import time
from pathlib import Path

import numpy as np

from robot_handover.control.coupling import paper_setting
from robot_handover.control.dmp_forcing import learn_min_jerk_forcing
from robot_handover.eval import study as scaffold
from robot_handover.eval.studies.trials import TrialFailure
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


@functools.lru_cache(maxsize=1)
def _forcing():
    """The min-jerk forcing term every episode's DMP starts from (learnt once)."""
    return learn_min_jerk_forcing(paper_setting("NR").dmp)


def study_trials(cfg: TransportStudyConfig) -> list[dict]:
    """Every participant x scenario x trial with its setting: the settings in randomised
    order over the participant's trials (002 §5.3.1); ``trial`` counts the trials of the
    setting, ``order`` the trials of the participant and scenario."""
    trials = []
    for p in range(cfg.participants):
        for si, scen in enumerate(cfg.scenarios):
            order = [s for s in cfg.settings for _ in range(cfg.trials_per_setting)]
            _child_rng(cfg.seed, p, si, 999).shuffle(order)
            counts = {s: 0 for s in cfg.settings}
            for k, setting in enumerate(order):
                trials.append({"participant": p, "scenario": scen, "setting": setting, "trial": counts[setting],
                               "order": k})
                counts[setting] += 1
    return trials


def trial_episode(cfg: TransportStudyConfig, trial: dict) -> EpisodeTrace:
    """The episode of ``trial`` (a row of :func:`study_trials`), from its own generators."""
    p, k = trial["participant"], trial["order"]
    si = list(cfg.scenarios).index(trial["scenario"])
    traits = ParticipantTraits.sample(_child_rng(cfg.seed, p))
    return run_episode(trial["setting"], trial["scenario"], _child_rng(cfg.seed, p, si, k), cfg, traits, _forcing(),
                       p, trial["trial"])


def example_traces(cfg: TransportStudyConfig, rows: list[dict]) -> dict[tuple[str, str], EpisodeTrace]:
    """Participant 0's first episode per (scenario, setting) that ran, run again for its
    trace (the rows keep the metrics only)."""
    examples: dict[tuple[str, str], EpisodeTrace] = {}
    for r in rows:
        if r["participant"] == 0 and "status" not in r and (r["scenario"], r["setting"]) not in examples:
            examples[(r["scenario"], r["setting"])] = trial_episode(cfg, r)
    return examples


class TransportStudy(scaffold.Study):
    """The transport study on the study scaffold: one kinematic episode per trial of
    :func:`study_trials`; a row keeps its wall time [s] as ``wall_s``."""

    name = "transport"
    config_type = TransportStudyConfig

    def trials(self, config: TransportStudyConfig) -> list[dict]:
        return study_trials(config)

    def run_trial(self, config: TransportStudyConfig, trial: dict) -> dict:
        t0 = time.perf_counter()
        tr = trial_episode(config, trial)
        return {**trial, "trial": tr.trial, **tr.metrics, "wall_s": time.perf_counter() - t0}

    def summarise(self, config: TransportStudyConfig, rows: list[dict]) -> dict:
        ran = [{k: v for k, v in r.items() if k != "wall_s"} for r in rows if "status" not in r]
        return {"table": summary_table(ran, config), "rows": ran,
                "elapsed_s": sum(float(r.get("wall_s", 0.0)) for r in rows)}

    def table(self, summary: dict) -> str:
        return format_table(summary["table"]) + "\n"

    def plots(self, rows: list[dict], summary: dict, out_dir: Path, *, config=None) -> list[Path]:
        return plot_coordination(example_traces(config, rows), out_dir) if config is not None else []

    def config_document(self, config: TransportStudyConfig) -> dict:
        return {"study": config, "settings": {s: paper_setting(s) for s in config.settings}}

    def label(self, trial: dict, row: dict) -> str:
        what = f"participant {trial['participant'] + 1} {trial['scenario']} {trial['setting']}"
        return what + (" NOT RUN" if "status" in row else "")


#: The transport study (``handover study transport``).
STUDY = TransportStudy()


def _failures(rows: list[dict]) -> list[tuple[dict, TrialFailure]]:
    """The trials that did not run: their identifying columns and failure."""
    keys = ("participant", "scenario", "setting", "order")
    return [({k: r[k] for k in keys}, TrialFailure(r["status"].removeprefix("not_run_"), r["reason"], r["traceback"]))
            for r in rows if "status" in r]


def run_study(cfg: TransportStudyConfig, progress: scaffold.Progress | None = None) -> dict:
    """Run every participant x scenario x setting x trial in memory; returns rows, traces
    to plot, the summary table and the failures."""
    trials = STUDY.trials(cfg)
    rows = []
    for n, trial in enumerate(trials, 1):
        rows.append(scaffold.trial_row(STUDY, cfg, trial))
        if progress is not None:
            progress(n, len(trials), STUDY.label(trial, rows[-1]))
    summary = STUDY.summarise(cfg, rows)
    return {"rows": summary["rows"], "examples": example_traces(cfg, rows), "table": summary["table"],
            "failures": _failures(rows)}


def main_study(cfg: TransportStudyConfig, out_dir: Path, progress=None) -> tuple[dict, dict[str, Path]]:
    """Run and write the study through :func:`robot_handover.eval.study.run_study`
    (rows.jsonl, resume, table.md, results.json, config.json, the PNGs); returns the
    results and the written paths."""
    out_dir = Path(out_dir)
    res = scaffold.run_study(STUDY, cfg, out_dir, progress)
    paths = {"table": out_dir / "table.md", "results": out_dir / "results.json", "config": out_dir / "config.json",
             "rows": out_dir / scaffold.ROWS_FILE}
    paths.update({f"coordination_{s}": out_dir / f"coordination_{s}.png" for s in cfg.scenarios
                  if (out_dir / f"coordination_{s}.png").is_file()})
    if (out_dir / "trial_failures.json").is_file():
        paths["trial_failures_json"] = out_dir / "trial_failures.json"
    return res, paths
