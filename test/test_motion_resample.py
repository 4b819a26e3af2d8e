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

"""Resampling against known signals: a sine position and constant-rate rotations."""

from finger_synth.motion.bvh import Motion, quaternions_to_euler, Skeleton
from finger_synth.motion.resample import resample, resample_times
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

AXIS = np.array([1.0, 1.0, 0.0]) / np.sqrt(2.0)
RATE = np.radians(90.0)  # rad/s about AXIS
FREQ = 1.5  # Hz of the root's x position


def known_take(fps, seconds=2.0):
    """Root: x = sin(2 pi FREQ t); joint B: RATE t about AXIS; joint C: one Z channel, 30 t deg."""
    skel = Skeleton(['A', 'B', 'C'], [-1, 0, 1], np.zeros((3, 3)) + [0, 1, 0],
                    [('Xposition', 'Yposition', 'Zposition', 'Zrotation', 'Xrotation',
                      'Yrotation'), ('Yrotation', 'Zrotation', 'Xrotation'), ('Zrotation',)])
    times = np.arange(int(round(seconds * fps)) + 1) / fps
    values = np.zeros((len(times), skel.n_channels))
    values[:, 0] = np.sin(2 * np.pi * FREQ * times)
    values[:, 1] = 0.9
    rot = Rotation.from_rotvec(np.outer(RATE * times, AXIS))
    values[:, 6:9] = quaternions_to_euler(rot.as_quat(), 'YZX')
    values[:, 9] = 30.0 * times
    return Motion(skel, 1.0 / fps, values)


@pytest.mark.parametrize('fps_in, fps_out', [(120.0, 30.0), (120.0, 50.0), (30.0, 120.0)])
def test_resampling_follows_the_known_signal(fps_in, fps_out):
    take = known_take(fps_in)
    out = resample(take, fps_out)
    times = np.arange(out.n_frames) / fps_out
    assert out.frame_time == pytest.approx(1.0 / fps_out)
    assert out.n_frames == int(round(2.0 * fps_out)) + 1
    assert out.skeleton.channels == take.skeleton.channels
    # Slerp is exact on a constant-rate rotation about a fixed axis; linear Euler would not be.
    got = Rotation.from_quat(out.local_rotations()[:, 1])
    want = Rotation.from_rotvec(np.outer(RATE * times, AXIS))
    assert np.max((got.inv() * want).magnitude()) < 1e-9
    np.testing.assert_allclose(out.values[:, 9], 30.0 * times, atol=1e-9)
    # Linear interpolation of the sine is within dt^2 / 8 * max|x''| of it.
    bound = (1.0 / fps_in) ** 2 / 8.0 * (2 * np.pi * FREQ) ** 2
    error = np.abs(out.values[:, 0] - np.sin(2 * np.pi * FREQ * times))
    assert error.max() <= bound + 1e-12
    np.testing.assert_allclose(out.values[:, 1], 0.9)


def test_euler_interpolation_would_fail_the_same_check():
    # Guard that the rotation check above can fail: interpolating the Euler channels linearly
    # between 120 Hz frames misses the true rotation by far more than 1e-9.
    take = known_take(120.0)
    times = np.arange(61) / 30.0 + 1.0 / 240.0
    euler = np.stack([np.interp(times, take.times(), take.values[:, c]) for c in (6, 7, 8)],
                     axis=1)
    got = Rotation.from_euler('YZX', euler, degrees=True)
    want = Rotation.from_rotvec(np.outer(RATE * times, AXIS))
    assert np.max((got.inv() * want).magnitude()) > 1e-6


def test_slerp_takes_the_short_way_across_180_degrees():
    skel = Skeleton(['A'], [-1], [[0, 0, 0]], [('Zrotation', 'Xrotation', 'Yrotation')])
    take = Motion(skel, 0.1, [[170.0, 0.0, 0.0], [-170.0, 0.0, 0.0]])
    out = resample(take, 20.0)
    assert out.n_frames == 3
    middle = Rotation.from_quat(out.local_rotations()[1, 0]).as_rotvec(degrees=True)
    np.testing.assert_allclose(np.abs(middle), [0, 0, 180.0], atol=1e-9)
    # The written angles stay continuous (no jump of 360 between frames).
    assert np.abs(np.diff(out.values[:, 0])).max() < 20.0


def test_times_and_edge_cases():
    np.testing.assert_allclose(resample_times(241, 1.0 / 120.0, 30.0), np.arange(61) / 30.0)
    assert len(resample_times(0, 0.01, 30.0)) == 0
    one = known_take(120.0, seconds=0.0)
    assert resample(one, 30.0).n_frames == 1
    with pytest.raises(ValueError, match='fps'):
        resample(one, 0.0)
