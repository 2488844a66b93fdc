"""Hand state (001 §V-A): palm centre, sphere, palm normal, gestures; the sim and mediapipe backends."""

from __future__ import annotations

import numpy as np
import pytest

from robot_handover.geometry.transforms import R_from_axis_angle, make_T, so3_exp
from robot_handover.perception.hand import PALM_KEYPOINTS, HandConfig, classify_gesture, hand_state
from robot_handover.perception.hand_backends import SimHandConfig, SimHandTracker, make_hand_tracker
from robot_handover.perception.hand_model import CURLED, gesture_keypoints, hand_keypoints
from robot_handover.perception.results import REASON_HAND_LOST, REASON_HAND_STALE
from robot_handover.signals import HandObservation

GESTURES = ("open_palm", "fist", "pointing")


def _random_pose(rng: np.random.Generator) -> np.ndarray:
    return make_T(so3_exp(rng.normal(size=3) * 1.5), rng.uniform(-0.5, 0.5, 3) + [0.6, 0.0, 1.0])


@pytest.mark.parametrize("gesture", GESTURES)
def test_gestures_are_labelled_in_any_pose_and_size(gesture: str) -> None:
    rng = np.random.default_rng(hash(gesture) % 2**32)
    for _ in range(25):
        k = gesture_keypoints(gesture, _random_pose(rng), scale=rng.uniform(0.8, 1.2))
        k = k + rng.normal(scale=0.002, size=k.shape)  # 2 mm of tracker noise
        assert classify_gesture(k) == gesture


def test_other_hand_shapes_are_not_misread() -> None:
    # Victory sign (index and middle extended): none of the three.
    k = hand_keypoints({"ring": CURLED, "pinky": CURLED}, thumb_out=False)
    assert classify_gesture(k) == "unknown"
    # Four fingers extended but the thumb folded: not an open palm.
    assert classify_gesture(hand_keypoints({}, thumb_out=False)) == "unknown"
    k = gesture_keypoints("open_palm")
    k[8] = np.nan
    assert classify_gesture(k) == "unknown"


def test_palm_centre_sphere_and_normal() -> None:
    T = make_T(R_from_axis_angle([1, 0, 0], np.pi / 2), [0.7, 0.1, 1.1])  # palm normal +z → world −y
    k = gesture_keypoints("open_palm", T)
    st = hand_state(HandObservation(1.0, k, True), p_world_camera=np.array([0.7, -1.0, 1.1]))
    assert st.ok and st.gesture == "open_palm" and st.t == 1.0
    assert st.p_world_palm == pytest.approx(k[list(PALM_KEYPOINTS)].mean(axis=0), abs=1e-12)
    assert st.n_world_palm == pytest.approx([0.0, -1.0, 0.0], abs=1e-9)
    assert st.palm_faces_camera
    assert st.radius_m == pytest.approx(HandConfig().sphere_radius_m)
    # Seen from the other side, the palm faces away; a left hand flips the normal.
    assert not hand_state(HandObservation(1.0, k, True), p_world_camera=np.array([0.7, 1.0, 1.1])).palm_faces_camera
    left = hand_state(HandObservation(1.0, k, True), HandConfig(handedness="left"))
    assert left.n_world_palm == pytest.approx([0.0, 1.0, 0.0], abs=1e-9)


def test_sim_backend_zero_noise_palm_within_1cm_and_noisy_within_1cm_mostly() -> None:
    rng = np.random.default_rng(0)
    truth = [HandObservation(0.01 * i, gesture_keypoints("open_palm", _random_pose(rng)), True) for i in range(200)]
    exact = SimHandTracker(SimHandConfig())
    noisy = SimHandTracker(SimHandConfig(noise_m=0.005, seed=1))
    err0, err5 = [], []
    for obs in truth:
        p_true = obs.keypoints_world[list(PALM_KEYPOINTS)].mean(axis=0)
        err0.append(np.linalg.norm(hand_state(exact.track(obs.t, None, obs)).p_world_palm - p_true))
        err5.append(np.linalg.norm(hand_state(noisy.track(obs.t, None, obs)).p_world_palm - p_true))
    assert max(err0) < 0.01 and max(err0) < 1e-12
    # 5 mm per coordinate, averaged over 6 keypoints: σ ≈ 2 mm per axis, 3.5 mm in norm.
    assert np.percentile(err5, 95) < 0.01


def test_sim_backend_latency_dropouts_and_lost_hand() -> None:
    k = gesture_keypoints("fist")
    tr = SimHandTracker(SimHandConfig(latency_s=0.05))
    first = tr.track(0.0, None, HandObservation(0.0, k, True))
    assert not first.valid  # nothing is 50 ms old yet
    for i in range(1, 11):
        obs = tr.track(0.01 * i, None, HandObservation(0.01 * i, k + 0.001 * i, True))
    assert obs.valid and obs.t == pytest.approx(0.05)
    assert obs.keypoints_world == pytest.approx(k + 0.005)
    drop = SimHandTracker(SimHandConfig(dropout=1.0))
    lost = drop.track(0.0, None, HandObservation(0.0, k, True))
    st = hand_state(lost)
    assert not lost.valid and not st.ok and st.reason == REASON_HAND_LOST
    stale = hand_state(HandObservation(0.0, k, True), t_now=1.0)
    assert not stale.ok and stale.reason.startswith(REASON_HAND_STALE)
    with pytest.raises(ValueError, match="hand tracker"):
        make_hand_tracker("leap")


def test_hand_leaving_the_camera_view_is_lost_then_found_again() -> None:
    from robot_handover.sim.perception_scenes import look_at_camera

    cam = look_at_camera([0.0, -1.0, 1.2], [0.0, 0.0, 1.2])  # looks along +y at a hand 1 m away
    tr = make_hand_tracker("sim", camera=(cam.intrinsics, cam.T_world_camera))
    states = []
    for i, x in enumerate((0.0, 0.3, 1.5, 0.2)):  # 1.5 m to the side: outside the ±0.52 m half-width
        k = gesture_keypoints("open_palm", make_T(np.eye(3), [x, 0.0, 1.2]))
        states.append(hand_state(tr.track(0.1 * i, None, HandObservation(0.1 * i, k, True))))
    assert [s.ok for s in states] == [True, True, False, True]
    assert states[2].reason == REASON_HAND_LOST


def test_mediapipe_backend_runs_offline_on_a_rendered_frame() -> None:
    pytest.importorskip("mediapipe", reason="optional extra 'hands' (pip install robot-handover[hands]) not installed")
    import os

    os.environ.setdefault("MUJOCO_GL", "egl")
    from robot_handover.sim.perception_scenes import PerceptionScene
    from perception_helpers import box_tool

    with PerceptionScene(box_tool()) as scene:
        scene.set_tool_pose(None)
        frame = scene.render()
    tracker = make_hand_tracker("mediapipe", static_image_mode=True)
    obs = tracker.track(frame.t, frame, None)
    tracker.close()
    # No hand in a table scene: a clean, invalid observation, and a lost hand state.
    assert not obs.valid and obs.keypoints_world.shape == (21, 3)
    assert hand_state(obs).reason == REASON_HAND_LOST
