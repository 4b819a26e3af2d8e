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
Shape one hand's finger output over time: smoothing, held output, fallback and recovery.

Time comes from the input stamps (seconds), so the result does not depend on when the node
happens to run. Exponential forms are used throughout because they are frame-rate independent:
after ``dt`` seconds a quantity has moved ``1 - exp(-dt / tau)`` of the way to its target.
"""

import dataclasses
import enum
import math

import numpy as np

# Below this remaining weight a recovery blend is over (1e-3 of a radian-sized step).
_RECOVERY_DONE = 1e-3


class Fallback(str, enum.Enum):
    """What a hand shows once its input has been lost or invalid for longer than hold_time."""

    EASE = 'ease'  # ease to the relaxed pose with fallback_time_constant
    HOLD = 'hold'  # keep the last output
    ZERO = 'zero'  # jump to all-zero joint angles


class Mode(str, enum.Enum):
    """Where a published hand pose came from (reported on the status topic)."""

    TRACKING = 'tracking'  # the estimator's output for a valid input frame
    HELD = 'held'  # input invalid (NaN or missing joints) for less than hold_time: last output
    FALLBACK = 'fallback'  # input invalid or body lost for longer: the fallback policy


@dataclasses.dataclass
class ShaperConfig:
    """
    Time constants (seconds) and policy of an OutputShaper.

    ``smoothing_time_constant`` 0 passes the estimator's output through unchanged.
    """

    fallback: Fallback = Fallback.EASE
    fallback_time_constant: float = 0.3
    smoothing_time_constant: float = 0.0
    hold_time: float = 0.2

    def __post_init__(self):
        try:
            self.fallback = Fallback(self.fallback)
        except ValueError:
            raise ValueError(f'fallback must be one of {", ".join(f.value for f in Fallback)}, '
                             f'got {self.fallback!r}') from None
        for name in ('fallback_time_constant', 'smoothing_time_constant', 'hold_time'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f'{name} must be a finite number >= 0, got {value!r}')


def _approach(current: np.ndarray, target: np.ndarray, dt: float, tau: float) -> np.ndarray:
    if tau <= 0.0:
        return target.copy()
    return target + (current - target) * math.exp(-max(dt, 0.0) / tau)


class OutputShaper:
    """
    Turn a hand's per-frame estimates into the pose that is published.

    Parameters
    ----------
    relaxed_pose : np.ndarray, shape (n_joints,)
        Pose (radians) the EASE fallback heads for and the first output before any valid frame.
    config : ShaperConfig

    """

    def __init__(self, relaxed_pose: np.ndarray, config: ShaperConfig | None = None):
        self.relaxed_pose = np.asarray(relaxed_pose, dtype=float).copy()
        if self.relaxed_pose.ndim != 1 or not np.all(np.isfinite(self.relaxed_pose)):
            raise ValueError('relaxed_pose must be a finite 1-D array, got shape '
                             f'{self.relaxed_pose.shape}')
        self.config = config or ShaperConfig()
        self.reset()

    def reset(self):
        """Forget the history (a new body, or the same body after a bridge restart)."""
        self._output = None  # last published pose
        self._time = None  # stamp (s) of the last published pose
        self._invalid_since = None
        self._in_fallback = False
        self._recover_from = None
        self._recover_time = None

    @property
    def output(self) -> np.ndarray | None:
        """Last pose returned (n_joints,), or None before the first call."""
        return None if self._output is None else self._output.copy()

    def update(self, estimate: np.ndarray, valid: bool, time: float) -> tuple[np.ndarray, Mode]:
        """
        Shape one frame: ``estimate`` (n_joints,) radians, ``valid`` flag, stamp in seconds.

        Returns the pose to publish (n_joints,) and where it came from.
        """
        estimate = np.asarray(estimate, dtype=float)
        valid = bool(valid) and estimate.shape == self.relaxed_pose.shape \
            and bool(np.isfinite(estimate).all())
        dt = 0.0 if self._time is None else time - self._time
        if not valid:
            if self._invalid_since is None:
                self._invalid_since = time
            if time - self._invalid_since < self.config.hold_time and self._output is not None:
                return self._publish(self._output, time, Mode.HELD)
            return self.fall_back(time)
        self._invalid_since = None
        if self._in_fallback:
            self._in_fallback = False
            self._recover_from = self._output
            self._recover_time = time
        target = estimate
        if self._recover_from is not None:
            weight = math.exp(-(time - self._recover_time)
                              / max(self.config.fallback_time_constant, 1e-9))
            if weight < _RECOVERY_DONE:
                self._recover_from = None
            else:
                target = estimate + (self._recover_from - estimate) * weight
        if self._output is None:
            pose = target.copy()
        else:
            pose = _approach(self._output, target, dt, self.config.smoothing_time_constant)
        return self._publish(pose, time, Mode.TRACKING)

    def fall_back(self, time: float) -> tuple[np.ndarray, Mode]:
        """
        Apply the fallback policy at stamp ``time`` (s); used for invalid input and lost bodies.

        Returns the pose to publish (n_joints,) and Mode.FALLBACK.
        """
        self._in_fallback = True
        self._recover_from = None
        previous = self.relaxed_pose if self._output is None else self._output
        policy = self.config.fallback
        if policy is Fallback.ZERO:
            pose = np.zeros_like(self.relaxed_pose)
        elif policy is Fallback.HOLD:
            pose = previous.copy()
        else:
            dt = 0.0 if self._time is None else time - self._time
            pose = _approach(previous, self.relaxed_pose, dt,
                             self.config.fallback_time_constant)
        return self._publish(pose, time, Mode.FALLBACK)

    def _publish(self, pose: np.ndarray, time: float, mode: Mode) -> tuple[np.ndarray, Mode]:
        self._output = pose
        self._time = time
        return pose.copy(), mode
