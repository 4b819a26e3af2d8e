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
Joint orientations derived from joint positions, for sources that send positions only.

Follows the sensor layer's convention (:mod:`finger_synth.sensor.kinect`): a joint's y axis
points along the bone toward its child (``BONE_CHILD``), z is the bone's normal, x = y cross z.
Positions fix y but not the twist about it; the twist is pinned by taking z as the component of
the body's forward direction (out of the chest, from the shoulder and hip lines and the spine)
perpendicular to the bone, and the body's up direction where the bone points forward (the
projection's own rule, :mod:`finger_synth.sensor.projection`, with the rest pose replaced by
the current torso). Wrists and hands take the twist from the thumb instead (the thumb joint
lies near the radial side, where the normal of these bones points, :data:`THUMB_TWIST` off),
so the hand's roll shows; the other bones' twist follows the torso: a stand-in.
"""

from finger_synth.sensor.kinect import BONE_CHILD, JOINT_INDEX, N_JOINTS, TrackingState

import numpy as np
from scipy.spatial.transform import Rotation


_J = JOINT_INDEX
_EPS = 1e-6
# Joints whose twist the thumb shows: the thumb lies on the radial side, where the projection
# puts the normal (z) of these bones in a palm-down rest pose.
_FOREARM = {_J[joint + side]: side for side in ('Left', 'Right') for joint in ('Wrist', 'Hand')}
# Angle from the wrist's normal to the thumb about the bone, toward +x for the left hand and
# -x for the right (the reference rig's rest hand: thumb joint at 17 degrees from the normal).
THUMB_TWIST = {'Left': 0.30, 'Right': -0.30}


def _unit(v: np.ndarray) -> np.ndarray | None:
    norm = float(np.linalg.norm(v))
    return v / norm if norm > _EPS and np.isfinite(norm) else None


def body_axes(positions: np.ndarray, valid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """
    Return the body's (forward, up) unit vectors in camera space.

    Forward points out of the performer's chest, up along the spine. Falls back to a
    performer standing upright facing the sensor (forward = camera -z, up = camera +y) when
    the shoulders, hips or spine are missing.
    """
    up = None
    if valid[_J['SpineShoulder']] and valid[_J['SpineBase']]:
        up = _unit(positions[_J['SpineShoulder']] - positions[_J['SpineBase']])
    left = None
    for a, b in (('ShoulderLeft', 'ShoulderRight'), ('HipLeft', 'HipRight')):
        if valid[_J[a]] and valid[_J[b]]:
            left = _unit(positions[_J[a]] - positions[_J[b]])
            if left is not None:
                break
    if up is None:
        up = np.array([0.0, 1.0, 0.0])
    if left is None:
        # A performer facing the sensor has their left on the sensor's right (camera -x).
        left = np.array([-1.0, 0.0, 0.0])
    forward = _unit(np.cross(left, up))
    if forward is None:
        return np.array([0.0, 0.0, -1.0]), np.array([0.0, 1.0, 0.0])
    return forward, _unit(np.cross(forward, left))


def orientations_from_positions(positions: np.ndarray, tracking: np.ndarray) -> np.ndarray:
    """
    Derive absolute joint orientations from positions.

    Parameters
    ----------
    positions
        (25, 3) camera-space metres (NaN where absent).
    tracking
        (25,) TrackingState values.

    Returns
    -------
    (25, 4) xyzw quaternions in camera space; NaN rows for end joints and for joints whose
    own or child position is missing.

    Raises
    ------
    ValueError
        wrong shapes.

    """
    positions = np.asarray(positions, dtype=float)
    tracking = np.asarray(tracking)
    if positions.shape != (N_JOINTS, 3) or tracking.shape != (N_JOINTS,):
        raise ValueError(f'positions must be ({N_JOINTS}, 3) and tracking ({N_JOINTS},), got '
                         f'{positions.shape} and {tracking.shape}')
    valid = (tracking != TrackingState.NOT_TRACKED) & np.isfinite(positions).all(axis=1)
    forward, up = body_axes(positions, valid)
    radial = {}
    for side in ('Left', 'Right'):
        wrist, thumb = _J['Wrist' + side], _J['Thumb' + side]
        if valid[wrist] and valid[thumb]:
            radial[side] = positions[thumb] - positions[wrist]
    out = np.full((N_JOINTS, 4), np.nan)
    for j in range(N_JOINTS):
        child = BONE_CHILD[j]
        if child < 0 or not (valid[j] and valid[child]):
            continue
        y = _unit(positions[child] - positions[j])
        if y is None:
            continue
        references = (forward, up)
        side = _FOREARM.get(j)
        if side in radial:
            thumb = _unit(radial[side] - np.dot(radial[side], y) * y)
            if thumb is not None:
                c, s = np.cos(THUMB_TWIST[side]), np.sin(THUMB_TWIST[side])
                references = (c * thumb - s * np.cross(y, thumb),) + references
        for reference in references:
            z = _unit(reference - np.dot(reference, y) * y)
            if z is not None and abs(np.dot(reference, y)) < 0.95:
                break
        x = np.cross(y, z)
        out[j] = Rotation.from_matrix(np.column_stack([x, y, z])).as_quat()
    return out


def fill_missing_orientations(positions: np.ndarray, orientations: np.ndarray,
                              tracking: np.ndarray) -> np.ndarray:
    """Return ``orientations`` with NaN rows replaced by derived ones where possible."""
    orientations = np.array(orientations, dtype=float)
    missing = ~np.isfinite(orientations).all(axis=1)
    if missing.any():
        derived = orientations_from_positions(positions, tracking)
        orientations[missing] = derived[missing]
    return orientations
