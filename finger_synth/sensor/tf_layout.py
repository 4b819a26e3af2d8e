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
The bridge's TF layout: one SensorFrame to a list of transforms and back.

Every tracked joint of a body becomes one transform ``<sensor_frame> -> <prefix><joint>_<id>``
(``joint`` the snake_case Kinect v2 name, e.g. ``wrist_right_1``), flat under the sensor frame
as openni_tracker does, so that a reader needs no tree walk and a lost joint never hides its
children. Translations and rotations are expressed in the REP 103 sensor frame (x forward out
of the sensor, y left, z up), converted from Kinect camera space with the sensor layer's
``camera_to_ros_*``. Joints reported NOT_TRACKED (or with non-finite data) are left out, never
published as zeros. Joints without an orientation of their own (the end joints, or a source
that has none) carry the identity rotation, which the inverse drops again for end joints.

TF has no field for the tracking state, so the bridge sends it alongside as key/value pairs
(:func:`tracking_key_values`); the inverse takes them back with :func:`tracking_from_key_values`.
Without them every joint present on TF counts as TRACKED.
"""

import functools
from typing import Iterable, Sequence

from finger_synth.sensor.kinect import (
    CAMERA_TO_ROS, camera_to_ros_positions, camera_to_ros_rotations, HAS_ORIENTATION, JOINTS,
    PARENT, SensorFrame, SNAKE_NAMES, TrackingState)

import numpy as np
from scipy.spatial.transform import Rotation


DEFAULT_SENSOR_FRAME = 'kinect_sensor'
IDENTITY = np.array([0.0, 0.0, 0.0, 1.0])

# Values of the tracking key/value pairs, one per TrackingState.
TRACKING_NAMES = {
    TrackingState.NOT_TRACKED: 'not_tracked',
    TrackingState.INFERRED: 'inferred',
    TrackingState.TRACKED: 'tracked',
}
_TRACKING_BY_NAME = {name: int(state) for state, name in TRACKING_NAMES.items()}
_SNAKE_INDEX = {name: j for j, name in enumerate(SNAKE_NAMES)}
# A copy: scipy before 1.10 refuses the read-only CAMERA_TO_ROS in Rotation.from_matrix.
_ROS_TO_CAMERA = Rotation.from_matrix(np.array(CAMERA_TO_ROS, dtype=float)).inv()

Transform = tuple[str, str, np.ndarray, np.ndarray]


def joint_frame_name(joint: int, body_id: int, prefix: str = '') -> str:
    """Return the TF frame name of Kinect joint index ``joint`` of body ``body_id``."""
    return f'{prefix}{SNAKE_NAMES[joint]}_{int(body_id)}'


# The largest body id of a frame name: what a ROS integer parameter (body_ids) can name.
MAX_FRAME_BODY_ID = 2 ** 63 - 1


def frame_body_id(text: str) -> int | None:
    """
    Return the body id that ``text`` (a frame name's part after its last ``_``) spells, or None.

    Only ASCII digits up to :data:`MAX_FRAME_BODY_ID` spell one: ``str.isdigit`` alone also
    takes '²' (which ``int`` refuses) and '٣' (another frame than '3'), and ``int`` refuses
    a string of more than 4,300 digits; either raised out of one foreign frame name and cost
    the whole TF message, the bodies in it included.
    """
    if not (text.isascii() and text.isdigit()) or len(text) > len(str(MAX_FRAME_BODY_ID)):
        return None
    value = int(text)
    return value if value <= MAX_FRAME_BODY_ID else None


# The synthesis node parses the same names every frame (bounded: made-up names only evict).
@functools.lru_cache(maxsize=4096)
def parse_joint_frame(name: str, prefix: str = '') -> tuple[int, int] | None:
    """Split ``<prefix><snake_joint>_<body_id>`` into (joint index, body id), else None."""
    if not name.startswith(prefix):
        return None
    joint, sep, body = name[len(prefix):].rpartition('_')
    body_id = frame_body_id(body) if sep and joint in _SNAKE_INDEX else None
    return None if body_id is None else (_SNAKE_INDEX[joint], body_id)


def _valid_rows(frame: SensorFrame) -> np.ndarray:
    positions = np.asarray(frame.positions, dtype=float)
    tracking = np.asarray(frame.tracking)
    return (tracking != TrackingState.NOT_TRACKED) & np.isfinite(positions).all(axis=1)


def skeleton_transforms(frame: SensorFrame, sensor_frame: str = DEFAULT_SENSOR_FRAME,
                        prefix: str = '') -> list[Transform]:
    """
    Convert one body's SensorFrame to the bridge's TF transforms.

    Parameters
    ----------
    frame
        Kinect camera-space frame; positions (25, 3) metres, orientations (25, 4) xyzw
        (NaN rows where none), tracking (25,) TrackingState values.
    sensor_frame
        parent frame of every joint frame.
    prefix
        prepended to every joint frame name.

    Returns
    -------
    list of ``(parent_frame, child_frame, translation (3,) metres, rotation (4,) xyzw)``
    in Kinect joint order, tracked and inferred joints only.

    Raises
    ------
    ValueError
        positions, orientations or tracking of the wrong shape.

    """
    positions = np.asarray(frame.positions, dtype=float)
    orientations = np.asarray(frame.orientations, dtype=float)
    tracking = np.asarray(frame.tracking)
    n = len(JOINTS)
    for label, array, shape in (('positions', positions, (n, 3)),
                                ('orientations', orientations, (n, 4)),
                                ('tracking', tracking, (n,))):
        if array.shape != shape:
            raise ValueError(f'SensorFrame.{label} must have shape {shape}, got {array.shape}')
    keep = _valid_rows(frame)
    if not keep.any():
        return []
    translations = camera_to_ros_positions(positions[keep])
    rotations = np.tile(IDENTITY, (int(keep.sum()), 1))
    has_q = (np.isfinite(orientations[keep]).all(axis=1)
             & (np.linalg.norm(np.nan_to_num(orientations[keep]), axis=1) > 1e-9))
    if has_q.any():
        rotations[has_q] = camera_to_ros_rotations(orientations[keep][has_q])
    # One sign per quaternion keeps published values stable from frame to frame.
    rotations[rotations[:, 3] < 0] *= -1.0
    return [(sensor_frame, joint_frame_name(j, frame.body_id, prefix), translations[i].copy(),
             rotations[i].copy())
            for i, j in enumerate(np.flatnonzero(keep))]


def _stacked(vectors: list, size: int) -> np.ndarray:
    """(n, size) floats of n vectors of ``size`` numbers each; ValueError for another size."""
    try:
        return np.array(vectors, dtype=float).reshape(len(vectors), size)
    except ValueError:
        # Ragged input: say which vector, as a reshape of each one would.
        return np.array([np.asarray(v, dtype=float).reshape(size) for v in vectors])


def _ros_to_camera_positions(points: np.ndarray) -> np.ndarray:
    # CAMERA_TO_ROS is a rotation, so its transpose undoes it.
    return np.asarray(points, dtype=float) @ np.asarray(CAMERA_TO_ROS, dtype=float)


def _ros_to_camera_rotations(quats: np.ndarray) -> np.ndarray:
    # camera_to_ros_rotations left-multiplies by CAMERA_TO_ROS (the joint axes keep their
    # meaning), so left-multiplying by its inverse undoes it.
    return (_ROS_TO_CAMERA * Rotation.from_quat(quats)).as_quat()


def frame_from_transforms(transforms: Iterable[Sequence], body_id: int,
                          sensor_frame: str = DEFAULT_SENSOR_FRAME, prefix: str = '',
                          tracking: np.ndarray | None = None,
                          time: float = float('nan'),
                          with_orientations: bool = True) -> SensorFrame:
    """
    Rebuild one body's SensorFrame from the bridge's transforms (inverse of the above).

    Parameters
    ----------
    transforms
        iterable of ``(parent_frame, child_frame, translation (3,), rotation
        (4,) xyzw)``; transforms of other bodies, other parents or other frames are ignored.
    body_id
        body to collect.
    sensor_frame
        the parent frame the bridge used.
    prefix
        the joint frame prefix the bridge used.
    tracking
        optional (25,) states from :func:`tracking_from_key_values`; joints present
        on TF count as TRACKED without it, and absent ones are always NOT_TRACKED.
    time
        SensorFrame.time (s), usually the TF stamp.
    with_orientations
        False leaves every orientation NaN and ignores the rotations (a reader of positions
        only, such as the hand features, saves the conversion).

    Returns
    -------
    SensorFrame in Kinect camera space; absent joints have NaN rows and NOT_TRACKED, end
    joints NaN orientations.

    """
    # joint index -> (translation, rotation); a joint given twice keeps its last transform
    found = {}
    for parent, child, translation, rotation in transforms:
        if parent != sensor_frame:
            continue
        parsed = parse_joint_frame(child, prefix)
        if parsed is None or parsed[1] != int(body_id):
            continue
        found[parsed[0]] = (translation, rotation)
    joints = sorted(found)
    # One array per kind, not per joint: the per-joint numpy calls were most of the cost.
    translations = _stacked([found[j][0] for j in joints], 3) if joints else None
    rotations = (_stacked([found[j][1] for j in joints], 4) if joints and with_orientations
                 else None)
    return frame_from_joint_arrays(np.array(joints, dtype=int), translations, body_id, time,
                                   rotations, tracking)


_NO_POSITIONS = np.full((len(JOINTS), 3), np.nan)
_NO_ORIENTATIONS = np.full((len(JOINTS), 4), np.nan)
_NOT_TRACKED = np.full(len(JOINTS), TrackingState.NOT_TRACKED, dtype=np.int8)
_NO_ORIENTATION = ~np.asarray(HAS_ORIENTATION, dtype=bool)


def frame_from_joint_arrays(joint_index: np.ndarray, translations: np.ndarray | None,
                            body_id: int, time: float = float('nan'),
                            rotations: np.ndarray | None = None,
                            tracking: np.ndarray | None = None) -> SensorFrame:
    """
    Build one body's SensorFrame from its joints' transforms as arrays (bridge TF layout).

    Parameters
    ----------
    joint_index
        (k,) distinct joint indices (order of :data:`JOINTS`) of the joints present.
    translations
        (k, 3) their translations under the sensor frame, metres (ROS axes); None when k = 0.
    body_id
        SensorFrame.body_id.
    time
        SensorFrame.time (s).
    rotations
        optional (k, 4) xyzw quaternions (ROS axes); None leaves every orientation NaN.
    tracking
        optional (25,) states, as in :func:`frame_from_transforms`.

    Returns
    -------
    SensorFrame in Kinect camera space, as :func:`frame_from_transforms` builds it.

    """
    n = len(JOINTS)
    # Copies of fixed blanks: np.full's Python-level set-up cost more than the filling.
    positions = _NO_POSITIONS.copy()
    orientations = _NO_ORIENTATIONS.copy()
    states = _NOT_TRACKED.copy()
    idx = np.asarray(joint_index, dtype=int)
    if idx.size:
        positions[idx] = _ros_to_camera_positions(translations)
        if rotations is not None:
            orientations[idx] = _ros_to_camera_rotations(rotations)
        states[idx] = TrackingState.TRACKED
        if tracking is not None:
            given = np.asarray(tracking, dtype=np.int8).reshape(n)
            states[idx] = np.where(given[idx] == TrackingState.NOT_TRACKED,
                                   TrackingState.INFERRED, given[idx])
    orientations[_NO_ORIENTATION] = np.nan
    return SensorFrame(time=float(time), positions=positions, orientations=orientations,
                       tracking=states, body_id=int(body_id))


def tracking_key_values(frame: SensorFrame) -> list[tuple[str, str]]:
    """
    Return the tracking state of every joint as ``(snake_joint, state_name)`` pairs.

    State names are ``'tracked'``, ``'inferred'`` and ``'not_tracked'``; a joint left off TF
    for non-finite data is reported ``'not_tracked'`` too.
    """
    valid = _valid_rows(frame)
    tracking = np.asarray(frame.tracking)
    return [(SNAKE_NAMES[j], TRACKING_NAMES[TrackingState(int(tracking[j]))] if valid[j]
             else TRACKING_NAMES[TrackingState.NOT_TRACKED])
            for j in range(len(JOINTS))]


def tracking_from_key_values(pairs: Iterable[tuple[str, str]]) -> np.ndarray:
    """
    Parse ``(snake_joint, state_name)`` pairs into (25,) int8 states.

    Unknown keys are ignored (room for other entries in the same message); joints not named
    are NOT_TRACKED.

    Raises
    ------
    ValueError
        a known joint with an unknown state name.

    """
    states = np.full(len(JOINTS), TrackingState.NOT_TRACKED, dtype=np.int8)
    for key, value in pairs:
        joint = _SNAKE_INDEX.get(key)
        if joint is None:
            continue
        if value not in _TRACKING_BY_NAME:
            raise ValueError(f'tracking state of {key!r}: {value!r} is not one of '
                             f'{sorted(_TRACKING_BY_NAME)}')
        states[joint] = _TRACKING_BY_NAME[value]
    return states


# How the bridge draws a skeleton in RViz; the bag writer draws it the same way.
BODY_COLOURS = ((0.2, 0.6, 1.0), (0.3, 0.9, 0.3), (1.0, 0.4, 0.4), (0.9, 0.9, 0.2),
                (0.8, 0.4, 1.0), (0.2, 0.9, 0.9))  # RGB per body id (modulo)
INFERRED_COLOUR = (1.0, 0.55, 0.0, 1.0)  # RGBA of joints the sensor only inferred
BONE_WIDTH = 0.02  # metres
JOINT_DIAMETER = 0.04  # metres
MARKER_LIFETIME_S = 0.3  # a body that stops being tracked disappears after this


def skeleton_lines(frame: SensorFrame) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    Return the drawable skeleton of one body in the REP 103 sensor frame.

    Parameters
    ----------
    frame
        Kinect camera-space SensorFrame.

    Returns
    -------
    bones : np.ndarray, shape (B, 2, 3)
        Start and end of every bone whose two joints are on TF, metres.
    joints : np.ndarray, shape (N, 3)
        Every joint on TF, metres.
    states : np.ndarray, shape (N,)
        Their TrackingState values.

    """
    keep = _valid_rows(frame)
    points = camera_to_ros_positions(np.asarray(frame.positions, dtype=float))
    bones = [(points[PARENT[j]], points[j]) for j in range(len(JOINTS))
             if PARENT[j] >= 0 and keep[j] and keep[PARENT[j]]]
    bones = np.array(bones).reshape(-1, 2, 3)
    return bones, points[keep], np.asarray(frame.tracking)[keep]


def mount_transform(world_frame: str, sensor_frame: str, xyz, rpy) -> Transform:
    """
    Return the static sensor mount as one ``(parent, child, translation, rotation)`` tuple.

    Parameters
    ----------
    world_frame
        parent frame (e.g. ``'world'``).
    sensor_frame
        the sensor's REP 103 frame.
    xyz
        (3,) metres, sensor origin in the world frame.
    rpy
        (3,) radians, roll, pitch, yaw (fixed axes x, y, z, as in URDF and tf2).

    """
    quaternion = Rotation.from_euler('xyz', np.asarray(rpy, dtype=float)).as_quat()
    return (world_frame, sensor_frame, np.asarray(xyz, dtype=float).reshape(3), quaternion)


def hand_mount_transforms(sensor_frame: str, body_id: int, prefix: str = '') -> list[Transform]:
    """
    Return the static attachment of the hand URDF (urdf/hands.urdf) to one body's wrists.

    ``<sensor_frame> -> body_<id>/hands_root`` and ``<prefix>wrist_<side>_<id> ->
    body_<id>/<lh|rh>_mount``, all identity: robot_state_publisher, run with
    ``frame_prefix`` ``body_<id>/``, then hangs the finger links off the performer's wrists.
    """
    hand = f'body_{int(body_id)}/'
    zero = np.zeros(3)
    transforms = [(sensor_frame, hand + 'hands_root', zero, IDENTITY.copy())]
    for side, short in (('left', 'lh'), ('right', 'rh')):
        transforms.append((f'{prefix}wrist_{side}_{int(body_id)}', f'{hand}{short}_mount',
                           zero.copy(), IDENTITY.copy()))
    return transforms
