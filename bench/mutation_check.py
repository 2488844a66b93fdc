"""A hand-made mutation check of the tests.

Flip one value or comparison in a core module (in a copy of ``src/``), run that module's
tests against the copy and report whether they fail.

A mutant the tests do not catch is a behaviour nobody checks. Each row names the module,
the change and the tests; the exit status is the number of mutants not caught.

    python bench/mutation_check.py            all mutants (~1 min)
    python bench/mutation_check.py 2 4        mutants 2 and 4 only
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: (module under src/robot_handover, the text, its mutant, the tests that should catch it)
MUTANTS: list[tuple[str, str, str, list[str]]] = [
    ("control/coupling.py", "self.C_t = p.k_t * m", "self.C_t = p.k_t * m * 0.5", ["tests/test_coupling.py"]),
    ("control/dmp.py", "return self.alpha_x / 4.0 if self.beta_x is None",
     "return self.alpha_x / 3.0 if self.beta_x is None", ["tests/test_dmp.py"]),
    ("eval/transfer_metrics.py", "if t[e] - t[s] >= config.settle_hold_s:", "if t[e] - t[s] >= 0.0:",
     ["tests/test_transfer_metrics.py"]),
    ("eval/transfer_metrics.py", "i_from = max(i0, int(np.searchsorted(t, release_time_s)))", "i_from = i0",
     ["tests/test_transfer_metrics.py"]),
    ("control/release.py", "return opening < s.opening0_m - c.empty_closing_m and",
     "return opening < s.opening0_m + c.empty_closing_m and", ["tests/test_release.py"]),
    ("control/release.py", "slope=(f_g0 - c.f_zlg_n) / weight,", "slope=(f_g0 - c.f_zlg_n) / (2.0 * weight),",
     ["tests/test_release.py"]),
    ("control/speed_separation.py", "max(self.min_speed_m_s, v_pfl, v_ssm)", "max(self.min_speed_m_s, v_ssm)",
     ["tests/test_speed_separation.py"]),
    ("sim/contact_limits.py", "TRANSIENT_FACTOR = 2.0", "TRANSIENT_FACTOR = 3.0", ["tests/test_contact_limits.py"]),
    ("episode/lift_turn.py", "v = 1.0 / (1.0 - r)", "v = 1.0 / (1.0 - 0.5 * r)", ["tests/test_lift_turn.py"]),
    ("control/dmp_transport.py", "return min(1.0, since / cfg.coupling_onset_s)",
     "return min(1.0, 2.0 * since / cfg.coupling_onset_s)", ["tests/test_dmp_transport.py"]),
    ("planning/tool_use/scene_view.py", "if np.median(A[:, 2]) <= B[:, 2].max() + config.post_rise_m:",
     "if np.median(A[:, 2]) <= B[:, 2].max() + 10 * config.post_rise_m:", ["tests/test_tool_use_view.py"]),
    ("planning/tool_use/scene_view.py", "    for _ in range(20):\n        d = rim - c", "    for _ in range(0):\n        d = rim - c",
     ["tests/test_tool_use_view.py"]),
]


def run_mutant(index: int) -> bool:
    """Apply mutant ``index`` to a copy of src/ and run its tests; True when they fail."""
    module, old, new, tests = MUTANTS[index]
    with tempfile.TemporaryDirectory(prefix="mutant-") as tmp:
        src = Path(tmp) / "src"
        shutil.copytree(ROOT / "src", src)
        path = src / "robot_handover" / module
        text = path.read_text()
        if text.count(old) != 1:
            raise SystemExit(f"mutant {index}: {old!r} occurs {text.count(old)} times in {module}, expected once")
        path.write_text(text.replace(old, new))
        env = dict(os.environ, PYTHONPATH=str(src), MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
        r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider", *tests],
                           cwd=ROOT, env=env, capture_output=True, text=True)
    return r.returncode != 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 epilog="examples:\n  python bench/mutation_check.py\n  python bench/mutation_check.py 2 4",
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("only", nargs="*", type=int, help=f"mutant indices (0-{len(MUTANTS) - 1}); default all")
    args = ap.parse_args(argv)
    bad = [i for i in args.only if not 0 <= i < len(MUTANTS)]
    if bad:
        ap.error(f"mutant indices {bad} out of range 0-{len(MUTANTS) - 1}")
    missed = 0
    for i in args.only or range(len(MUTANTS)):
        module, old, new, _ = MUTANTS[i]
        caught = run_mutant(i)
        missed += not caught
        print(f"[{i}] {module}: {old!r} -> {new!r}: {'caught' if caught else 'NOT caught'}", flush=True)
    print(f"{missed} of {len(args.only) or len(MUTANTS)} mutants not caught")
    return missed


if __name__ == "__main__":
    sys.exit(main())
