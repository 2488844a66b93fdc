"""Load estimation three ways (003 §V-B) on synthetic signals."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robot_handover.control.load_estimation import (
    ButterworthLowPass,
    JointErrorLoadConfig,
    JointErrorLoadEstimator,
    JointTorqueLoadConfig,
    JointTorqueLoadEstimator,
    LoadSignalFault,
    WristForceLoadEstimator,
    calibrate_joint_error_gain,
)
from robot_handover.control.parts import ReleaseInputs
from robot_handover.signals import GripperState, JointState, Wrench

W = 4.0


def inp(t, force_z=-10.0, q=None, q_cmd=None, tau=None) -> ReleaseInputs:
    z6 = np.zeros(6)
    js = JointState(t=t, q=z6 if q is None else np.asarray(q, float), dq=z6, tau=z6 if tau is None else np.asarray(tau, float),
                    q_cmd=z6 if q_cmd is None else np.asarray(q_cmd, float))
    return ReleaseInputs(t=t, wrench=Wrench(t, np.array([0.0, 0.0, force_z]), np.zeros(3)),
                         wrench_tare=Wrench(0.0, np.array([0.1, -0.2, -10.0]), np.zeros(3)), joint=js,
                         gripper=GripperState(t, 0.03, 1.0, 5.0, 5.0), near_goal=True, tcp_accel_world=np.zeros(3))


def test_lowpass_passes_dc_and_attenuates_nyquist() -> None:
    lp = ButterworthLowPass(30.0, 0.002)
    lp.reset(2.0)
    assert lp.filter(2.0) == pytest.approx(2.0, abs=1e-12)
    lp.reset(0.0)
    ys = [lp.filter((-1.0) ** k) for k in range(400)]
    assert max(abs(y) for y in ys[200:]) < 0.02  # 250 Hz through a 30 Hz 2nd-order filter: < -35 dB


def test_wrist_estimate_is_weight_at_tare_and_falls_as_the_receiver_lifts() -> None:
    e = WristForceLoadEstimator()
    e.reset(W)
    assert e.update(inp(0.0, -10.0)) == pytest.approx(W)
    for k in range(1, 200):
        v = e.update(inp(0.002 * k, -10.0 + W + 0.5))  # the receiver carries the weight and pulls 0.5 N
    assert v == pytest.approx(-0.5, abs=1e-3)


def test_wrist_faults_on_nan_and_saturation() -> None:
    e = WristForceLoadEstimator()
    e.reset(W)
    with pytest.raises(LoadSignalFault, match="not finite"):
        e.update(inp(0.0, float("nan")))
    with pytest.raises(LoadSignalFault, match="saturated"):
        e.update(inp(0.0, -300.0))


def test_joint_torque_eq2() -> None:
    cfg = JointTorqueLoadConfig(joint_index=4, lever_arm_m=0.12, torque_sign=-1.0, cutoff_hz=10.0)
    e = JointTorqueLoadEstimator(cfg)
    e.reset(W)
    tau_hold = -(0.3 + 0.12 * W)  # offset 0.3 N m plus the load's moment, servo answers negative
    assert e.update(inp(0.0, tau=[0, 0, 0, 0, tau_hold, 0])) == pytest.approx(W)
    for k in range(1, 400):
        v = e.update(inp(0.002 * k, tau=[0, 0, 0, 0, -(0.3 + 0.12 * 1.0), 0]))  # 1 N left
    assert v == pytest.approx(1.0, abs=1e-3)


def test_joint_error_eq5_with_known_weight_calibration() -> None:
    P, L = 500.0, 0.42  # servo stiffness [N m/rad], lever [m]
    dtheta = lambda f: -0.002 - f * L / P  # noqa: E731  (gravity sag offset, load drives the joint positive)
    K = calibrate_joint_error_gain(dtheta(0.0), dtheta(5.0), 5.0)
    assert K == pytest.approx(-L / P, rel=1e-9)
    e = JointErrorLoadEstimator(JointErrorLoadConfig(joint_index=2, gain_rad_per_n=K))
    e.reset(W)
    # q_cmd - q = dtheta
    assert e.update(inp(0.0, q=[0, 0, -dtheta(W), 0, 0, 0])) == pytest.approx(W)
    for k in range(1, 300):
        v = e.update(inp(0.002 * k, q=[0, 0, -dtheta(-0.4), 0, 0, 0]))
    assert v == pytest.approx(-0.4, abs=1e-3)


def test_calibration_refuses_a_joint_that_does_not_see_the_load() -> None:
    with pytest.raises(ValueError, match="does not see the load"):
        calibrate_joint_error_gain(0.001, 0.001, 5.0)
    with pytest.raises(ValueError, match="known_weight_n"):
        calibrate_joint_error_gain(0.0, 0.01, 0.0)
