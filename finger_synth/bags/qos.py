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
QoS profiles written into bags, in the exact YAML form rosbag2 uses for format version 8.

rosbag2 keeps, per topic, the QoS profiles its publishers offered (``offered_qos_profiles``);
``ros2 bag play`` offers the same reliability and durability again on replay. ``/tf_static``
must be transient-local, or late joiners (RViz, tf2 buffers) never see the static transforms.

For bag format versions up to 8, rosbag2 (Humble's and Jazzy's readers alike) stores the list
as a YAML *string*, enums as integers (rmw values), written by yaml-cpp in block style in the
field order of ``rosbag2_storage/qos.cpp``. :func:`offered_qos_yaml` reproduces that string
byte for byte, so that a bag written here looks like one recorded by rosbag2.
"""

from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)

# rmw's "default" duration: no deadline, no lifespan, the middleware's lease duration.
_UNSPECIFIED = QosTime(0, 0)


def make_qos(depth, transient_local=False, reliable=True):
    """
    Return a keep-last rosbags ``Qos`` profile.

    Parameters
    ----------
    depth
        history depth (messages), at least 1.
    transient_local
        True for latched topics such as ``/tf_static``.
    reliable
        reliable (True) or best-effort delivery.

    Returns
    -------
    rosbags.interfaces.Qos

    """
    if int(depth) < 1:
        raise ValueError(f'QoS depth must be at least 1, got {depth}')
    return Qos(
        QosHistory.KEEP_LAST,
        int(depth),
        QosReliability.RELIABLE if reliable else QosReliability.BEST_EFFORT,
        QosDurability.TRANSIENT_LOCAL if transient_local else QosDurability.VOLATILE,
        _UNSPECIFIED,
        _UNSPECIFIED,
        QosLiveliness.AUTOMATIC,
        _UNSPECIFIED,
        False,
    )


# The profiles the kinect_bridge offers (see finger_synth/nodes/kinect_bridge.py).
TF_STATIC_QOS = make_qos(1, transient_local=True)
TF_QOS = make_qos(100)
DEFAULT_QOS = make_qos(10)


def _time_yaml(name, value):
    return f'  {name}:\n    sec: {value.sec}\n    nsec: {value.nsec}\n'


def offered_qos_yaml(profiles):
    """
    Serialise QoS profiles as rosbag2 writes ``offered_qos_profiles`` for version <= 8.

    Parameters
    ----------
    profiles
        sequence of rosbags ``Qos``.

    Returns
    -------
    str: the YAML text (empty string for no profiles, as rosbag2 writes).

    """
    text = ''
    for qos in profiles:
        text += (
            f'- history: {qos.history.value}\n'
            f'  depth: {qos.depth}\n'
            f'  reliability: {qos.reliability.value}\n'
            f'  durability: {qos.durability.value}\n'
            + _time_yaml('deadline', qos.deadline)
            + _time_yaml('lifespan', qos.lifespan)
            + f'  liveliness: {qos.liveliness.value}\n'
            + _time_yaml('liveliness_lease_duration', qos.liveliness_lease_duration)
            + '  avoid_ros_namespace_conventions: '
            + ('true' if qos.avoid_ros_namespace_conventions else 'false') + '\n'
        )
    return text.rstrip('\n')
