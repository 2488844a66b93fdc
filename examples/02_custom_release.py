"""A release policy of one's own, plugged into the episode by name.

Shows: the ``ReleasePolicy`` protocol (``reset(tool_mass_kg, t0)`` once the transfer
starts, then ``step(ReleaseInputs) -> ReleaseCommand`` every control tick, 2 ms, until a
command says ``released``), ``register_release`` and one episode of the baseline preset
with the new part. The policy here lets go once the receiver has carried most of the
tool's weight for a moment.

Run:  MUJOCO_GL=egl python examples/02_custom_release.py [--seed N] [--share 0.8]   (~15 s)
"""

import argparse
from dataclasses import replace

import numpy as np

import robot_handover as rh

G = 9.81  # [m/s^2]


class FirmTakeRelease:
    """Open once the receiver has held at least ``share`` of the tool's weight for ``hold_s`` [s].

    The wrist reading minus its tare (taken with the tool held still) is the force the
    receiver adds [N], lifting or pulling. The release waits for the episode's interlock:
    the TCP at the handover pose (``near_goal``) and the receiver's hand at the handle.
    """

    def __init__(self, share: float = 0.8, hold_s: float = 0.1) -> None:
        if not 0.0 < share <= 1.0:
            raise ValueError(f"share must be in (0, 1] of the tool's weight, got {share!r}")
        self.share, self.hold_s = share, hold_s
        self.released_by = f"firm take ({share:.0%} of the weight for {hold_s:.2f} s)"  # named in the record
        self._weight_n, self._since = 0.0, None

    def reset(self, tool_mass_kg: float, t0: float) -> None:
        self._weight_n, self._since = G * tool_mass_kg, None

    def step(self, inp: rh.ReleaseInputs) -> rh.ReleaseCommand:
        added_n = float(np.linalg.norm(inp.wrench.force - inp.wrench_tare.force))
        if not np.isfinite(added_n):  # a broken sensor: keep holding, say why
            return rh.ReleaseCommand(close=1.0, force_limit_n=None, released=False, fault="wrist force not finite")
        if added_n >= self.share * self._weight_n and inp.near_goal and inp.hand_at_handle:
            self._since = inp.t if self._since is None else self._since
        else:
            self._since = None
        released = self._since is not None and inp.t - self._since >= self.hold_s
        return rh.ReleaseCommand(close=0.0 if released else 1.0, force_limit_n=None, released=released)


ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("--seed", type=int, default=0)
ap.add_argument("--share", type=float, default=0.8, help="share of the tool's weight the receiver must hold")
ap.add_argument("--out", default=None, help="record folder (default: no record written)")
args = ap.parse_args()

rh.register_release("firm-take", lambda cfg: FirmTakeRelease(share=args.share))  # a fresh policy per episode
cfg = replace(rh.apply_preset(rh.default_config("demo"), "baseline"), release="firm-take")
run = rh.run_scenario(rh.with_seed(cfg, args.seed), out_dir=args.out, plots=False)
rec, m = run.record, run.record["metrics"]
released = next((e for e in rec["events"] if e["event"] == "released"), None)


def num(key: str, fmt: str = ".2f") -> str:
    return "n/a" if m.get(key) is None else format(m[key], fmt)


print(f"release: {rec['config']['scenario']['release']}; success: {rec['success']}")
print(f"released at {num('release_time_s')} s by {released['by'] if released else 'nobody'}")
print(f"transfer time: {num('transfer_time_s')} s, MERL: {num('merl_percent', '.1f')} %")
raise SystemExit(0 if rec["success"] else 1)
