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
Build rosbags message objects (TF, markers, JointState) from plain arrays.

The bag layer works with the pure-Python ``rosbags`` type store, never with rclpy, so that
bags can be written and checked anywhere. Message definitions are the ROS 2 Jazzy ones; for
the types used here their fields, and so their wire format, are Humble's too (Jazzy's
Marker.msg only adds the constant ARROW_STRIP; Humble has no RIHS01 type hashes and ignores
them).
"""

import numpy as np
from rosbags.typesys import get_typestore, Stores

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)

TF_MESSAGE = 'tf2_msgs/msg/TFMessage'
MARKER_ARRAY = 'visualization_msgs/msg/MarkerArray'
JOINT_STATE = 'sensor_msgs/msg/JointState'
DIAGNOSTIC_ARRAY = 'diagnostic_msgs/msg/DiagnosticArray'

_T = TYPESTORE.types
_Time = _T['builtin_interfaces/msg/Time']
_Duration = _T['builtin_interfaces/msg/Duration']
_Header = _T['std_msgs/msg/Header']
_Vector3 = _T['geometry_msgs/msg/Vector3']
_Quaternion = _T['geometry_msgs/msg/Quaternion']
_Point = _T['geometry_msgs/msg/Point']
_Pose = _T['geometry_msgs/msg/Pose']
_Transform = _T['geometry_msgs/msg/Transform']
_TransformStamped = _T['geometry_msgs/msg/TransformStamped']
_ColorRGBA = _T['std_msgs/msg/ColorRGBA']
_Marker = _T['visualization_msgs/msg/Marker']
_MeshFile = _T['visualization_msgs/msg/MeshFile']
_CompressedImage = _T['sensor_msgs/msg/CompressedImage']

# visualization_msgs/Marker type and action constants (Marker.msg).
MARKER_LINE_LIST = 5
MARKER_SPHERE_LIST = 7
MARKER_ADD = 0
MARKER_DELETEALL = 3


# builtin_interfaces/Time holds int32 seconds: the last stamp it can carry (2038-01-19).
MAX_STAMP_NS = (2 ** 31 - 1) * 1_000_000_000 + 999_999_999


def time_msg(stamp_ns):
    """Return a ``builtin_interfaces/Time`` for ``stamp_ns`` (int, 0 to MAX_STAMP_NS ns)."""
    stamp_ns = int(stamp_ns)
    if stamp_ns < 0:
        raise ValueError(f'stamp must be >= 0 ns, got {stamp_ns}')
    if stamp_ns > MAX_STAMP_NS:
        # Serialising it raised struct.error ('argument out of range') from deep in rosbags.
        raise ValueError(f'stamp {stamp_ns / 1e9:.3f} s is past 2038-01-19T03:14:07Z, the '
                         'last one builtin_interfaces/Time (int32 seconds) holds')
    return _Time(sec=stamp_ns // 1_000_000_000, nanosec=stamp_ns % 1_000_000_000)


def stamp_ns_of(stamp):
    """Return the nanoseconds (int) of a ``builtin_interfaces/Time``-like object."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def header(stamp_ns, frame_id=''):
    """Return a ``std_msgs/Header`` with the given stamp (ns) and frame."""
    return _Header(stamp=time_msg(stamp_ns), frame_id=str(frame_id))


def tf_message(stamp_ns, transforms):
    """
    Build a ``tf2_msgs/TFMessage``.

    Parameters
    ----------
    stamp_ns
        stamp of every transform (int, nanoseconds).
    transforms
        iterable of ``(parent_frame, child_frame, translation (3,) metres,
        rotation (4,) quaternion xyzw)``, as returned by
        ``finger_synth.sensor.tf_layout.skeleton_transforms``.

    Returns
    -------
    rosbags TFMessage object.

    """
    items = []
    for parent, child, translation, rotation in transforms:
        t = np.asarray(translation, dtype=float).reshape(3)
        q = np.asarray(rotation, dtype=float).reshape(4)
        items.append(_TransformStamped(
            header=header(stamp_ns, parent),
            child_frame_id=str(child),
            transform=_Transform(
                translation=_Vector3(x=float(t[0]), y=float(t[1]), z=float(t[2])),
                rotation=_Quaternion(x=float(q[0]), y=float(q[1]), z=float(q[2]),
                                     w=float(q[3])))))
    return _T[TF_MESSAGE](transforms=items)


def joint_state_message(stamp_ns, names, positions, velocities=None, efforts=None,
                        frame_id=''):
    """
    Build a ``sensor_msgs/JointState``.

    Parameters
    ----------
    stamp_ns
        header stamp (int, nanoseconds).
    names
        N joint names.
    positions
        (N,) radians.
    velocities
        optional (N,) rad/s.
    efforts
        optional (N,).
    frame_id
        header frame (usually empty for JointState).

    Returns
    -------
    rosbags JointState object.

    """
    names = [str(n) for n in names]
    columns = []
    for label, values in (('positions', positions), ('velocities', velocities),
                          ('efforts', efforts)):
        array = np.zeros(0) if values is None else np.asarray(values, dtype=np.float64)
        if values is not None and array.shape != (len(names),):
            raise ValueError(f'JointState {label} must have shape ({len(names)},), '
                             f'got {array.shape}')
        columns.append(array.copy())
    return _T[JOINT_STATE](header=header(stamp_ns, frame_id), name=names,
                           position=columns[0], velocity=columns[1], effort=columns[2])


def _color(rgba):
    r, g, b, a = (float(c) for c in rgba)
    return _ColorRGBA(r=r, g=g, b=b, a=a)


def marker(stamp_ns, frame_id, ns, marker_id, marker_type, points, scale, rgba,
           lifetime_s=0.0, action=MARKER_ADD, colours=None):
    """
    Build one ``visualization_msgs/Marker`` with an identity pose.

    Parameters
    ----------
    stamp_ns
        header stamp (int, nanoseconds).
    frame_id
        frame the points are expressed in.
    ns
        marker namespace.
    marker_id
        marker id within the namespace.
    marker_type
        Marker type constant (e.g. :data:`MARKER_LINE_LIST`).
    points
        (P, 3) metres.
    scale
        line width or sphere diameter (metres), used for x, y and z.
    rgba
        (4,) colour, 0..1.
    lifetime_s
        0 keeps the marker until replaced.
    action
        Marker action constant.
    colours
        optional (P, 4) per-point colours, 0..1.

    Returns
    -------
    rosbags Marker object.

    """
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    lifetime_ns = int(round(float(lifetime_s) * 1e9))
    return _Marker(
        header=header(stamp_ns, frame_id), ns=str(ns), id=int(marker_id),
        type=int(marker_type), action=int(action),
        pose=_Pose(position=_Point(x=0.0, y=0.0, z=0.0),
                   orientation=_Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)),
        scale=_Vector3(x=float(scale), y=float(scale), z=float(scale)),
        color=_color(rgba),
        lifetime=_Duration(sec=lifetime_ns // 1_000_000_000,
                           nanosec=lifetime_ns % 1_000_000_000),
        frame_locked=False,
        points=[_Point(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in points],
        colors=[] if colours is None else [_color(c) for c in colours],
        texture_resource='',
        texture=_CompressedImage(header=header(0), format='', data=np.zeros(0, np.uint8)),
        uv_coordinates=[],
        text='',
        mesh_resource='',
        mesh_file=_MeshFile(filename='', data=np.zeros(0, np.uint8)),
        mesh_use_embedded_materials=False)


def marker_array_message(markers):
    """Build a ``visualization_msgs/MarkerArray`` from rosbags Marker objects."""
    return _T[MARKER_ARRAY](markers=list(markers))


def diagnostic_array_message(stamp_ns, frame_id, statuses):
    """
    Build a ``diagnostic_msgs/DiagnosticArray``.

    Parameters
    ----------
    stamp_ns
        header stamp (int, nanoseconds).
    frame_id
        header frame.
    statuses
        iterable of ``(level, name, message, hardware_id, [(key, value), ...])``.

    """
    items = []
    for level, name, text, hardware_id, values in statuses:
        items.append(_T['diagnostic_msgs/msg/DiagnosticStatus'](
            level=int(level), name=str(name), message=str(text), hardware_id=str(hardware_id),
            values=[_T['diagnostic_msgs/msg/KeyValue'](key=str(k), value=str(v))
                    for k, v in values]))
    return _T[DIAGNOSTIC_ARRAY](header=header(stamp_ns, frame_id), status=items)


def serialize(message, msgtype):
    """Return the CDR bytes (with encapsulation header, as rosbag2 stores them)."""
    return bytes(TYPESTORE.serialize_cdr(message, msgtype))


def deserialize(data, msgtype):
    """
    Return the rosbags message object for CDR ``data`` of type ``msgtype``.

    Trailing bytes after the message are ignored: Fast DDS (and so ``ros2 bag record`` and
    rclpy's ``serialize_message``) pads serialised messages, which rosbags' strict
    ``deserialize_cdr`` refuses.
    """
    data = memoryview(data)
    if len(data) < 4:
        raise ValueError(f'{msgtype}: {len(data)} bytes is too short for a CDR message')
    msgdef = TYPESTORE.get_msgdef(msgtype)
    decode = msgdef.deserialize_cdr_le if data[1] == 1 else msgdef.deserialize_cdr_be
    message, _ = decode(data[4:], 0, msgdef.cls, TYPESTORE)
    return message
