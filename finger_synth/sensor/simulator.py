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
A simulated Kinect v2: noise, drift, inferred and lost joints and dropped frames, seeded.

It degrades a noise-free :class:`~finger_synth.sensor.kinect.SensorSkeleton` (from
:func:`~finger_synth.sensor.projection.project_to_sensor`) the way a depth sensor's body
tracker does. The model, per joint:

- white Gaussian position jitter (``position_std`` metres per axis) plus a slow drift, an
  Ornstein-Uhlenbeck offset with stationary standard deviation ``drift_std`` and time
  constant ``drift_time`` seconds;
- orientation noise: a random rotation vector, Gaussian with ``orientation_std`` radians per
  axis, composed onto the absolute orientation;
- tracking episodes: a two-state-per-joint Markov chain. A tracked joint becomes INFERRED at
  ``inferred_rate`` episodes per second and stays so for ``inferred_duration`` seconds on
  average (its noise multiplied by ``inferred_noise_scale``), or becomes NOT_TRACKED at
  ``lost_rate`` per second for ``lost_duration`` seconds on average (positions and
  orientations NaN). Hands, hand tips, thumbs and feet, which a real sensor loses most, have
  their rates multiplied by ``extremity_factor``;
- dropped frames: each frame is removed with probability ``drop_probability``.

Rates are per second, so a skeleton at any frame rate gets the same statistics; the Kinect v2
rate is 30 Hz (:data:`KINECT_RATE`) and :func:`simulate_take` resamples to it.
"""

import dataclasses

from finger_synth.motion.resample import resample
from finger_synth.sensor.kinect import JOINT_INDEX, N_JOINTS, SensorSkeleton, TrackingState
from finger_synth.sensor.projection import CameraPose, project_to_sensor
import numpy as np
from scipy.spatial.transform import Rotation


KINECT_RATE = 30.0

EXTREMITIES = ('HandLeft', 'HandRight', 'HandTipLeft', 'HandTipRight', 'ThumbLeft',
               'ThumbRight', 'FootLeft', 'FootRight')


@dataclasses.dataclass(frozen=True)
class SensorNoise:
    """
    Noise and dropout parameters of the simulated sensor (defaults near a Kinect v2).

    Attributes
    ----------
    position_std : float
        White position jitter per axis, metres.
    drift_std : float
        Stationary standard deviation of the slow position drift per axis, metres.
    drift_time : float
        Time constant of the drift, seconds.
    orientation_std : float
        Orientation jitter per rotation-vector axis, radians.
    inferred_rate : float
        INFERRED episodes per joint per second.
    inferred_duration : float
        Mean INFERRED episode length, seconds.
    inferred_noise_scale : float
        Multiplies the jitter (position and orientation) of an INFERRED joint.
    lost_rate : float
        NOT_TRACKED episodes per joint per second.
    lost_duration : float
        Mean NOT_TRACKED episode length, seconds.
    extremity_factor : float
        Multiplies both episode rates for the joints in ``EXTREMITIES``.
    drop_probability : float
        Probability that a frame is missing, 0 to 1.

    """

    position_std: float = 0.005
    drift_std: float = 0.01
    drift_time: float = 2.0
    orientation_std: float = 0.03
    inferred_rate: float = 0.02
    inferred_duration: float = 0.5
    inferred_noise_scale: float = 3.0
    lost_rate: float = 0.005
    lost_duration: float = 0.3
    extremity_factor: float = 4.0
    drop_probability: float = 0.01

    def __post_init__(self):
        """Refuse negative or non-finite parameters, naming the field."""
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if not np.isfinite(value) or value < 0:
                raise ValueError(f'SensorNoise.{field.name} must be finite and >= 0, '
                                 f'got {value}')
        for name in ('drift_time', 'inferred_duration', 'lost_duration'):
            if getattr(self, name) <= 0:
                raise ValueError(f'SensorNoise.{name} must be > 0, got {getattr(self, name)}')
        if self.drop_probability > 1:
            raise ValueError(f'SensorNoise.drop_probability must be <= 1, '
                             f'got {self.drop_probability}')

    @classmethod
    def none(cls):
        """Return parameters that change nothing (a perfect sensor)."""
        return cls(position_std=0.0, drift_std=0.0, orientation_std=0.0, inferred_rate=0.0,
                   lost_rate=0.0, drop_probability=0.0)


class SimulatedSensor:
    """
    Degrade noise-free sensor skeletons with seeded noise and dropouts.

    Parameters
    ----------
    noise : SensorNoise
        The noise model.
    seed : int or numpy.random.Generator or None
        Seeds the generator; the same seed and input give the same output.

    """

    def __init__(self, noise=SensorNoise(), seed=None):
        """Keep the noise parameters and make the random generator."""
        self.noise = noise
        self.rng_ = np.random.default_rng(seed)

    def _states(self, times):
        """Tracking state per frame and joint, (T, 25) int8, from the episode chains."""
        noise = self.noise
        n = times.shape[0]
        dt = np.diff(times, prepend=times[0] - (times[1] - times[0] if n > 1 else 1.0))
        factor = np.ones(N_JOINTS)
        factor[[JOINT_INDEX[name] for name in EXTREMITIES]] = noise.extremity_factor
        states = np.full((n, N_JOINTS), TrackingState.TRACKED, dtype=np.int8)
        current = states[0].copy() if n else None
        draws = self.rng_.random((n, 2, N_JOINTS))
        for i in range(n):
            step = max(float(dt[i]), 0.0)
            to_inferred = 1.0 - np.exp(-noise.inferred_rate * factor * step)
            to_lost = 1.0 - np.exp(-noise.lost_rate * factor * step)
            end_inferred = 1.0 - np.exp(-step / noise.inferred_duration)
            end_lost = 1.0 - np.exp(-step / noise.lost_duration)
            tracked = current == TrackingState.TRACKED
            u, v = draws[i]
            new = current.copy()
            new[tracked & (u < to_lost)] = TrackingState.NOT_TRACKED
            new[tracked & (u >= to_lost) & (u < to_lost + to_inferred)] = TrackingState.INFERRED
            new[(current == TrackingState.INFERRED) & (v < end_inferred)] = TrackingState.TRACKED
            new[(current == TrackingState.NOT_TRACKED) & (v < end_lost)] = TrackingState.TRACKED
            current = new
            states[i] = current
        return states

    def _drift(self, times):
        """Ornstein-Uhlenbeck position offsets, (T, 25, 3) metres."""
        noise = self.noise
        n = times.shape[0]
        out = np.zeros((n, N_JOINTS, 3))
        if noise.drift_std == 0 or n == 0:
            return out
        kicks = self.rng_.standard_normal((n, N_JOINTS, 3))
        out[0] = noise.drift_std * kicks[0]
        decay = np.exp(-np.clip(np.diff(times), 0, None) / noise.drift_time)
        for i in range(1, n):
            a = decay[i - 1]
            out[i] = a * out[i - 1] + noise.drift_std * np.sqrt(1 - a * a) * kicks[i]
        return out

    def apply(self, skeleton):
        """
        Return a degraded copy of ``skeleton``.

        Parameters
        ----------
        skeleton : SensorSkeleton
            Noise-free input (T frames), camera space.

        Returns
        -------
        SensorSkeleton
            T' <= T frames (dropped frames removed, the others keep their times). Joints the
            input lacks stay NOT_TRACKED; lost joints are NOT_TRACKED with NaN position and
            orientation; INFERRED joints are noisier.

        """
        if not isinstance(skeleton, SensorSkeleton):
            raise TypeError(f'apply expects a SensorSkeleton, got {type(skeleton).__name__}')
        noise = self.noise
        times = skeleton.times
        n = len(skeleton)
        states = self._states(times)
        states = np.minimum(states, skeleton.tracking)
        scale = np.where(states == TrackingState.INFERRED, noise.inferred_noise_scale, 1.0)
        jitter = noise.position_std * self.rng_.standard_normal((n, N_JOINTS, 3))
        positions = skeleton.positions + self._drift(times) + scale[..., None] * jitter
        rotvecs = noise.orientation_std * self.rng_.standard_normal((n, N_JOINTS, 3))
        orientations = skeleton.orientations.copy()
        has = np.isfinite(orientations).all(axis=2)
        if has.any():
            kick = Rotation.from_rotvec((scale[..., None] * rotvecs)[has])
            orientations[has] = (kick * Rotation.from_quat(orientations[has])).as_quat()
        lost = states == TrackingState.NOT_TRACKED
        positions[lost] = np.nan
        orientations[lost] = np.nan
        keep = self.rng_.random(n) >= noise.drop_probability
        return SensorSkeleton(times[keep], positions[keep], orientations[keep], states[keep],
                              skeleton.body_id)


def simulate_take(motion, mapping, noise=SensorNoise(), seed=None, camera=CameraPose(),
                  rate=KINECT_RATE):
    """
    Record a mocap take with the simulated sensor: resample, project, degrade.

    Parameters
    ----------
    motion : finger_synth.motion.bvh.Motion
        The take at any frame rate.
    mapping : finger_synth.motion.mapping.SkeletonMapping
        Roles of its joints.
    noise : SensorNoise
        The noise model (``SensorNoise.none()`` for a perfect sensor).
    seed : int or numpy.random.Generator or None
        Seeds the noise.
    camera : CameraPose
        Where the sensor stands.
    rate : float
        Sensor frame rate, Hz.

    Returns
    -------
    SensorSkeleton
        About ``duration * rate`` frames in Kinect camera space.

    """
    clean = project_to_sensor(resample(motion, rate), mapping, camera)
    return SimulatedSensor(noise, seed).apply(clean)
