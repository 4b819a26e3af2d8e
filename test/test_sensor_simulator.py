# Copyright 2026 The finger_synth Authors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""The simulated sensor: noise levels, drift, inferred and lost joints, dropped frames, seeds."""

from finger_synth.corpus.generator import generate_take, TakeSpec
from finger_synth.motion.mapping import resolve_mapping
from finger_synth.sensor.kinect import HAS_ORIENTATION, JOINT_INDEX, TrackingState
from finger_synth.sensor.simulator import (EXTREMITIES, KINECT_RATE, SensorNoise,
                                           simulate_take, SimulatedSensor)
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

QUIET = {'position_std': 0.0, 'drift_std': 0.0, 'orientation_std': 0.0, 'inferred_rate': 0.0,
         'lost_rate': 0.0, 'drop_probability': 0.0}


@pytest.fixture(scope='module')
def clean():
    """Record one synthetic take with a perfect sensor at 30 Hz."""
    motion, _, _ = generate_take(TakeSpec('rep01', 'protocol', 0), seed=2)
    mapping = resolve_mapping('vicon', motion.skeleton)
    return simulate_take(motion, mapping, SensorNoise.none(), seed=0)


def _angles(a, b):
    return (Rotation.from_quat(a).inv() * Rotation.from_quat(b)).magnitude()


def test_perfect_sensor_changes_nothing(clean):
    again = SimulatedSensor(SensorNoise.none(), seed=4).apply(clean)
    np.testing.assert_array_equal(again.positions, clean.positions)
    np.testing.assert_allclose(np.abs(np.sum(again.orientations * clean.orientations, 2))[
        :, HAS_ORIENTATION], 1.0, atol=1e-12)
    assert (again.tracking == TrackingState.TRACKED).all()


def test_simulated_take_runs_at_the_kinect_rate(clean):
    assert KINECT_RATE == 30.0
    np.testing.assert_allclose(np.diff(clean.times), 1 / 30.0, atol=1e-9)


def test_position_jitter_has_the_configured_spread(clean):
    noisy = SimulatedSensor(SensorNoise(**dict(QUIET, position_std=0.01)), seed=1).apply(clean)
    error = noisy.positions - clean.positions
    assert np.std(error) == pytest.approx(0.01, rel=0.05)
    assert abs(np.mean(error)) < 0.001
    # White: neighbouring frames are uncorrelated.
    flat = error.reshape(len(noisy), -1)
    assert abs(np.mean(flat[1:] * flat[:-1]) / np.var(flat)) < 0.05


def test_drift_is_slow_and_has_the_configured_spread(clean):
    noise = SensorNoise(**dict(QUIET, drift_std=0.02, drift_time=2.0))
    noisy = SimulatedSensor(noise, seed=2).apply(clean)
    error = (noisy.positions - clean.positions).reshape(len(noisy), -1)
    assert np.std(error) == pytest.approx(0.02, rel=0.2)
    lag1 = np.mean(error[1:] * error[:-1]) / np.var(error)
    assert lag1 == pytest.approx(np.exp(-1 / 30.0 / 2.0), abs=0.02)


def test_orientation_noise_has_the_configured_spread(clean):
    sigma = 0.05
    noisy = SimulatedSensor(SensorNoise(**dict(QUIET, orientation_std=sigma)),
                            seed=3).apply(clean)
    angles = _angles(clean.orientations[:, HAS_ORIENTATION].reshape(-1, 4),
                     noisy.orientations[:, HAS_ORIENTATION].reshape(-1, 4))
    # The magnitude of a 3-D Gaussian rotation vector is Maxwell distributed.
    assert np.mean(angles) == pytest.approx(2 * sigma * np.sqrt(2 / np.pi), rel=0.05)
    np.testing.assert_array_equal(noisy.positions, clean.positions)


def test_inferred_joints_are_marked_and_noisier(clean):
    noise = SensorNoise(**dict(QUIET, position_std=0.01, inferred_rate=0.5,
                               inferred_duration=0.5, inferred_noise_scale=4.0))
    noisy = SimulatedSensor(noise, seed=4).apply(clean)
    inferred = noisy.tracking == TrackingState.INFERRED
    tracked = noisy.tracking == TrackingState.TRACKED
    assert inferred.any() and tracked.any()
    assert not (noisy.tracking == TrackingState.NOT_TRACKED).any()
    error = np.linalg.norm(noisy.positions - clean.positions, axis=2)
    assert np.mean(error[inferred]) / np.mean(error[tracked]) == pytest.approx(4.0, rel=0.15)
    # Extremities are lost to inference more often than the torso.
    extremities = [JOINT_INDEX[n] for n in EXTREMITIES]
    torso = [JOINT_INDEX[n] for n in ('SpineBase', 'SpineMid', 'SpineShoulder', 'Neck')]
    assert inferred[:, extremities].mean() > 1.5 * inferred[:, torso].mean()


def test_lost_joints_are_nan_and_come_back(clean):
    rate, duration = 0.2, 0.5
    noise = SensorNoise(**dict(QUIET, lost_rate=rate, lost_duration=duration,
                               extremity_factor=1.0))
    noisy = SimulatedSensor(noise, seed=5).apply(clean)
    lost = noisy.tracking == TrackingState.NOT_TRACKED
    assert np.isnan(noisy.positions[lost]).all()
    assert np.isnan(noisy.orientations[lost]).all()
    assert np.isfinite(noisy.positions[~lost]).all()
    # Stationary share of a two-state chain: rate * duration / (1 + rate * duration).
    assert lost.mean() == pytest.approx(rate * duration / (1 + rate * duration), rel=0.25)
    # Episodes end: most lost joints are tracked again a second later.
    later = np.roll(lost, -30, axis=0)[:-30]
    assert later[lost[:-30]].mean() < 0.5


def test_dropped_frames_are_removed_and_keep_their_times(clean):
    noise = SensorNoise(**dict(QUIET, drop_probability=0.2))
    noisy = SimulatedSensor(noise, seed=6).apply(clean)
    assert len(noisy) == pytest.approx(0.8 * len(clean), rel=0.08)
    kept = np.searchsorted(clean.times, noisy.times)
    np.testing.assert_array_equal(clean.times[kept], noisy.times)
    np.testing.assert_array_equal(noisy.positions, clean.positions[kept])


def test_same_seed_same_output_other_seed_other_output(clean):
    a = SimulatedSensor(SensorNoise(), seed=9).apply(clean)
    b = SimulatedSensor(SensorNoise(), seed=9).apply(clean)
    c = SimulatedSensor(SensorNoise(), seed=10).apply(clean)
    np.testing.assert_array_equal(a.positions, b.positions)
    np.testing.assert_array_equal(a.tracking, b.tracking)
    assert len(a) != len(c) or not np.allclose(a.positions, c.positions, equal_nan=True)


def test_joints_the_input_lacks_stay_not_tracked(clean):
    positions = clean.positions.copy()
    positions[:, JOINT_INDEX['FootLeft']] = np.nan
    tracking = clean.tracking.copy()
    tracking[:, JOINT_INDEX['FootLeft']] = TrackingState.NOT_TRACKED
    partial = type(clean)(clean.times, positions, clean.orientations, tracking)
    noisy = SimulatedSensor(SensorNoise(inferred_rate=1.0), seed=7).apply(partial)
    assert (noisy.tracking[:, JOINT_INDEX['FootLeft']] == TrackingState.NOT_TRACKED).all()


def test_bad_noise_parameters_name_the_field():
    with pytest.raises(ValueError, match='position_std'):
        SensorNoise(position_std=-0.1)
    with pytest.raises(ValueError, match='drop_probability'):
        SensorNoise(drop_probability=1.5)
    with pytest.raises(ValueError, match='lost_duration'):
        SensorNoise(lost_duration=0.0)
    with pytest.raises(TypeError, match='SensorSkeleton'):
        SimulatedSensor().apply(np.zeros((3, 25, 3)))
