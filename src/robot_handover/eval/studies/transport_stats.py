"""The transport study's statistics as the paper's Table 2 (002;
:mod:`robot_handover.eval.studies.transport_study`): mean and 95 % BCa bootstrap interval
(``scipy.stats.bootstrap``) and pairwise Kruskal-Wallis p-values against NR
(``scipy.stats.kruskal``), per scenario and setting."""

from __future__ import annotations

import math

import numpy as np

from robot_handover.eval.studies.transport_study_config import TransportStudyConfig


def summarize(values: list[float], seed: int) -> dict[str, float]:
    """Mean and 95 % BCa bootstrap interval of the finite ``values``."""
    from scipy.stats import bootstrap

    x = np.asarray([v for v in values if math.isfinite(v)], float)
    out = {"n": float(len(x)), "mean": float(np.mean(x)) if len(x) else math.nan, "ci_low": math.nan, "ci_high": math.nan}
    if len(x) >= 3 and np.ptp(x) > 0:
        res = bootstrap((x,), np.mean, confidence_level=0.95, method="BCa", n_resamples=2000, random_state=seed)
        out["ci_low"], out["ci_high"] = float(res.confidence_interval.low), float(res.confidence_interval.high)
    elif len(x):
        out["ci_low"] = out["ci_high"] = out["mean"]
    return out


def kruskal_p(a: list[float], b: list[float]) -> float:
    """Kruskal-Wallis p-value between two groups (finite values only)."""
    from scipy.stats import kruskal

    a = [v for v in a if math.isfinite(v)]
    b = [v for v in b if math.isfinite(v)]
    if len(a) < 2 or len(b) < 2 or (np.ptp(a + b) == 0):
        return math.nan
    return float(kruskal(a, b).pvalue)


def summary_table(rows: list[dict], cfg: TransportStudyConfig) -> list[dict]:
    """Per scenario and setting: completion and idle (mean, BCa CI), delay, completion rate,
    and Kruskal-Wallis p against NR."""
    out = []
    for scen in cfg.scenarios:
        by = {s: [r for r in rows if r["scenario"] == scen and r["setting"] == s] for s in cfg.settings}
        for s in cfg.settings:
            rs = by[s]
            comp = [r["task_completion_s"] for r in rs]
            idle = [r["robot_idle_percent"] for r in rs if math.isfinite(r["task_completion_s"])]
            row = {
                "scenario": scen,
                "setting": s,
                "n": len(rs),
                "completed_percent": 100.0 * float(np.mean([r["completed"] for r in rs])) if rs else math.nan,
                "completion_s": summarize(comp, cfg.seed),
                "idle_percent": summarize(idle, cfg.seed),
                "speed_peak_delay_s": float(np.nanmean([r["speed_peak_delay_s"] for r in rs])) if rs else math.nan,
                "min_robot_hand_distance_m": float(np.nanmin([r["min_robot_hand_distance_m"] for r in rs])) if rs else math.nan,
            }
            if s != "NR" and "NR" in by:
                row["p_completion_vs_NR"] = kruskal_p([r["task_completion_s"] for r in by["NR"]], comp)
                row["p_idle_vs_NR"] = kruskal_p(
                    [r["robot_idle_percent"] for r in by["NR"] if math.isfinite(r["task_completion_s"])], idle
                )
            out.append(row)
    return out
