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

"""
Keyframed channels with minimum-jerk interpolation, evaluated for all frames at once.

Between two keys a channel moves along the minimum-jerk profile
``s(u) = 10 u^3 - 15 u^4 + 6 u^5`` (zero velocity and acceleration at both keys), the
classic model of a point-to-point human reach (Flash and Hogan 1985). Vector channels
interpolate linearly along that profile; rotation channels slerp along it. Before the first
key and after the last a channel holds its value.
"""

import numpy as np
from scipy.spatial.transform import Rotation


def minimum_jerk(u):
    """Return the minimum-jerk profile of ``u`` in [0, 1] (array, clipped), same shape."""
    u = np.clip(u, 0.0, 1.0)
    return u * u * u * (10.0 + u * (-15.0 + 6.0 * u))


class Channel:
    """
    One keyframed quantity: a vector of fixed size, or a rotation.

    Parameters
    ----------
    size : int
        Vector length; for a rotation channel keys are quaternions xyzw (size 4).
    rotation : bool
        Slerp the keys (quaternions xyzw) instead of interpolating linearly.

    """

    def __init__(self, size, rotation=False):
        """Start with no keys."""
        self.size = int(size)
        self.rotation = bool(rotation)
        self.times = []
        self.values = []

    def key(self, time, value):
        """
        Set the value at ``time`` seconds; keys must come in time order.

        A key at the time of the last one replaces it.
        """
        value = np.asarray(value, dtype=float).reshape(self.size)
        time = float(time)
        if self.times and time < self.times[-1] - 1e-9:
            raise ValueError(f'key at {time:.4f} s before the last key at {self.times[-1]:.4f} s')
        if self.times and time <= self.times[-1] + 1e-9:
            self.values[-1] = value
            return
        self.times.append(time)
        self.values.append(value)

    def last(self):
        """Return the value of the last key (a copy)."""
        if not self.values:
            raise ValueError('channel has no keys')
        return self.values[-1].copy()

    def evaluate(self, times):
        """
        Interpolate the channel at ``times``.

        Parameters
        ----------
        times : array_like, shape (F,)
            Seconds.

        Returns
        -------
        np.ndarray, shape (F, size)
            Values; rotation channels give unit quaternions xyzw.

        """
        times = np.asarray(times, dtype=float)
        if not self.times:
            raise ValueError('channel has no keys')
        keys = np.asarray(self.times)
        values = np.stack(self.values)
        if len(keys) == 1:
            out = np.repeat(values, len(times), axis=0)
            return _normalised(out) if self.rotation else out
        k = np.clip(np.searchsorted(keys, times, side='right') - 1, 0, len(keys) - 2)
        s = minimum_jerk((times - keys[k]) / (keys[k + 1] - keys[k]))[:, None]
        if not self.rotation:
            return values[k] + s * (values[k + 1] - values[k])
        start = Rotation.from_quat(values[k])
        step = (start.inv() * Rotation.from_quat(values[k + 1])).as_rotvec()
        return (start * Rotation.from_rotvec(s * step)).as_quat()


def _normalised(quats):
    return quats / np.linalg.norm(quats, axis=1, keepdims=True)
