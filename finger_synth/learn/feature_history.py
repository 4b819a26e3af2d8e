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
The temporal state of the hand features h_t (:mod:`finger_synth.learn.features`).

The body size (the running mean arm length that scales the joints to arm lengths), the
exponentially smoothed joints, velocities and wrist speed, restarted after a gap: one
:class:`FeatureHistory` per hand, stepped by the batch ``hand_features`` and the streaming
``HandFeatureStream`` alike, so both give the same numbers. :func:`step_histories` steps the
histories of many hands or takes at once (the node's bodies, training's takes): its steady
branch is the step's arithmetic elementwise over rows, and a row in a restart branch goes
through its own step, so the numbers stay the same to the bit (a test holds both to that).
"""

import numpy as np

# step_histories of this many rows or fewer steps each history alone (as fast, and simpler).
_ONE_BY_ONE = 2


def _in_hand_frame(hand, thumb, v):
    """Express v (3,) in the hand's frame: x along ``hand``, y ``thumb`` made orthogonal."""
    across = thumb - np.dot(thumb, hand) * hand
    norm = np.sqrt(np.dot(across, across))
    # A thumb along the palm direction leaves the twist undefined: no frame, no number.
    across = across / norm if norm > 1e-9 else np.full(3, np.nan)
    axes = np.stack([hand, across, np.cross(hand, across)])
    return axes @ v


class FeatureHistory:
    """The temporal state of one hand's h_t, shared by the batch and streaming paths."""

    def __init__(self):
        self.reset()

    def reset(self):
        """Forget the body size, the smoothed joints and the velocities."""
        self.length_sum = 0.0
        self.length_count = 0
        self.time = None
        self.joints = None
        self.distance = None
        self.speed = None

    def step(self, time, joints, directions, arm_length, rest, spec):
        """
        Take one valid frame; return its unweighted feature row, shape (spec.n_features,).

        Parameters
        ----------
        time : float
            Frame time, seconds.
        joints : np.ndarray, shape (3, 3)
            Shoulder, elbow, wrist relative to the root in the root frame, metres
            (:func:`~finger_synth.learn.features.arm_geometry`).
        directions : np.ndarray, shape (3 or 4, 3)
            Upper arm, forearm, hand (and thumb) unit vectors.
        arm_length : float
            Upper arm plus forearm, metres.
        rest : np.ndarray, shape (3,)
            Rest wrist, arm lengths.
        spec : HandFeatureSpec
            Groups, smoothing and gap rules.

        """
        self.length_sum += float(arm_length)
        self.length_count += 1
        scale = self.length_sum / self.length_count
        joints = joints / scale
        restart = (self.time is None or not (time > self.time)
                   or time - self.time > spec.max_gap)
        keep = spec.smoothing
        if not restart and keep > 0:
            joints = keep * self.joints + (1.0 - keep) * joints
        wrist = joints[2] - joints[0]
        offset = wrist - rest
        distance = float(np.sqrt((offset * offset).sum()))
        if restart:
            velocity = np.zeros((3, 3))
            speed = None
            delta_d = 0.0
            delta_v = 0.0
        else:
            dt = time - self.time
            velocity = (joints - self.joints) / dt
            wrist_velocity = velocity[2] - velocity[0]
            speed = float(np.sqrt((wrist_velocity * wrist_velocity).sum()))
            if self.speed is not None and keep > 0:
                speed = keep * self.speed + (1.0 - keep) * speed
            delta_d = (distance - self.distance) / dt
            delta_v = 0.0 if self.speed is None else (speed - self.speed) / dt
        self.time = time
        self.joints = joints
        self.distance = distance
        self.speed = speed
        return _feature_rows(directions, velocity, delta_d, delta_v, wrist, distance, spec)


def step_histories(histories, times, joints, directions, arm_length, rest, spec):
    """
    :meth:`FeatureHistory.step` of N histories at once (the hands of several bodies).

    Parameters
    ----------
    histories : sequence of FeatureHistory
        N distinct histories; each moves as its own ``step`` would move it.
    times : np.ndarray, shape (N,)
        Frame times, seconds.
    joints : np.ndarray, shape (N, 3, 3)
        Shoulder, elbow, wrist per row, metres.
    directions : np.ndarray, shape (N, 3 or 4, 3)
        Unit bone vectors per row.
    arm_length : np.ndarray, shape (N,)
        Upper arm plus forearm per row, metres.
    rest : np.ndarray, shape (N, 3)
        Rest wrist per row, arm lengths.
    spec : HandFeatureSpec
        One spec for all rows.

    Returns
    -------
    np.ndarray, shape (N, spec.n_features)
        Unweighted rows; row k is exactly ``histories[k].step`` of row k.

    """
    previous_time = np.array([np.nan if h.time is None or h.speed is None else h.time
                              for h in histories])
    dt = times - previous_time
    steady = (dt > 0) & (dt <= spec.max_gap)
    if len(histories) <= _ONE_BY_ONE or not steady.any():
        return np.array([h.step(float(t), j, d, float(a), r, spec) for h, t, j, d, a, r
                         in zip(histories, times, joints, directions, arm_length, rest)])
    if not steady.all():
        # A row that restarts, or whose speed restarted last frame, takes the scalar step's
        # branches (a history's first frames, a gap); the others go on as one step.
        rows = np.empty((len(histories), spec.n_features))
        for k in np.flatnonzero(~steady):
            rows[k] = histories[k].step(float(times[k]), joints[k], directions[k],
                                        float(arm_length[k]), rest[k], spec)
        going = np.flatnonzero(steady)
        rows[going] = _steady_steps([histories[k] for k in going], times[going], dt[going],
                                    joints[going], directions[going], arm_length[going],
                                    rest[going], spec)
        return rows
    return _steady_steps(histories, times, dt, joints, directions, arm_length, rest, spec)


def _steady_steps(histories, times, dt, joints, directions, arm_length, rest, spec):
    """
    :func:`step_histories` of rows all in the step's steady branch (``dt`` (N,) s).

    The scalar step's operations of that branch, elementwise over the rows, in its order.
    """
    length_sum = np.array([h.length_sum for h in histories]) + arm_length
    length_count = np.array([h.length_count for h in histories]) + 1
    joints = joints / (length_sum / length_count)[:, None, None]
    previous_joints = np.array([h.joints for h in histories])
    keep = spec.smoothing
    if keep > 0:
        joints = keep * previous_joints + (1.0 - keep) * joints
    wrist = joints[:, 2] - joints[:, 0]
    offset = wrist - rest
    distance = np.sqrt((offset * offset).sum(axis=-1))
    velocity = (joints - previous_joints) / dt[:, None, None]
    wrist_velocity = velocity[:, 2] - velocity[:, 0]
    speed = np.sqrt((wrist_velocity * wrist_velocity).sum(axis=-1))
    previous_speed = np.array([h.speed for h in histories])
    if keep > 0:
        speed = keep * previous_speed + (1.0 - keep) * speed
    delta_d = (distance - np.array([h.distance for h in histories])) / dt
    delta_v = (speed - previous_speed) / dt
    for k, history in enumerate(histories):
        history.length_sum = float(length_sum[k])
        history.length_count = int(length_count[k])
        history.time = float(times[k])
        history.joints = joints[k]
        history.distance = float(distance[k])
        history.speed = float(speed[k])
    return _feature_rows(directions, velocity, delta_d, delta_v, wrist, distance, spec)


def _feature_rows(directions, velocity, delta_d, delta_v, wrist, distance, spec):
    """
    Concatenate a step's parts in ``spec.groups`` order: one row, or N rows (leading axis).

    ``directions`` (..., 3 or 4, 3), ``velocity`` (..., 3, 3), ``wrist`` (..., 3); ``delta_d``,
    ``delta_v`` and ``distance`` scalars or (N,).
    """
    def column(value):
        return np.asarray(value, float)[..., None]

    parts = {
        'upper_arm': directions[..., 0, :],
        'forearm': directions[..., 1, :],
        'hand': directions[..., 2, :],
        'thumb': directions[..., -1, :],
        'shoulder_velocity': velocity[..., 0, :],
        'elbow_velocity': velocity[..., 1, :],
        'wrist_velocity': velocity[..., 2, :],
        'delta_d': column(delta_d),
        'delta_v': column(delta_v),
        'wrist_position': wrist,
        'distance': column(distance),
    }
    if 'wrist_angles' in spec.groups:
        parts['wrist_angles'] = (
            _in_hand_frame(directions[2], directions[-1], directions[1]) if directions.ndim == 2
            else np.array([_in_hand_frame(d[2], d[-1], d[1]) for d in directions]))
    return np.concatenate([np.asarray(parts[g], float) for g in spec.groups], axis=-1)
