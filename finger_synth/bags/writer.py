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
Streaming rosbag2 writer (format version 8, MCAP or SQLite 3) on top of ``rosbags``.

Version 8 is the newest format Humble's ``ros2 bag play`` reads and Jazzy's reads too. Topics
are registered on first use with the QoS they are offered with on the live graph (see
:mod:`finger_synth.bags.qos`); the receive time of each message (``log_time_ns``) defaults to
its header stamp, which is what ``ros2 bag record`` with ``--use-sim-time`` would store.

Example::

    with BagRecorder('out/run1', storage='mcap') as bag:
        bag.write_joint_state('/finger_joint_states', stamp_ns, names, positions)
"""

from pathlib import Path
from unittest import mock

from finger_synth.bags import messages
from finger_synth.bags.qos import DEFAULT_QOS, offered_qos_yaml, TF_QOS, TF_STATIC_QOS
from rosbags.rosbag2 import StoragePlugin, Writer, WriterError

BAG_VERSION = 8
STORAGES = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}


class BagError(ValueError):
    """A bag could not be written or read; ``str()`` names the bag and the cause."""


class BagRecorder:
    """
    Write messages to a new rosbag2 directory, one call per message.

    Parameters
    ----------
    path
        bag directory to create (must not exist yet).
    storage
        ``'mcap'`` (default) or ``'sqlite3'``.

    Raises
    ------
    BagError
        unknown storage, or the directory exists already.

    """

    def __init__(self, path, storage='mcap'):
        if storage not in STORAGES:
            raise BagError(f'{path}: unknown storage {storage!r}, expected one of '
                           f'{sorted(STORAGES)}')
        self.path = Path(path)
        self.storage = storage
        self._connections = {}
        self.counts = {}
        if self.path.exists():
            # rosbags' own message would repeat the path after ours.
            raise BagError(f'{self.path}: exists already')
        try:
            self._writer = Writer(self.path, version=BAG_VERSION,
                                  storage_plugin=STORAGES[storage])
            self._writer.open()
        except WriterError as error:
            raise BagError(f'{self.path}: {error}') from None
        self._open = True

    def __enter__(self):
        """Return self (the bag is already open)."""
        return self

    def __exit__(self, exc_type, exc, traceback):
        """Close the bag (also after an error, so that what was written stays readable)."""
        self.close()

    def _connection(self, topic, msgtype, qos):
        key = topic
        if key in self._connections:
            connection = self._connections[key]
            if connection.msgtype != msgtype:
                raise BagError(f'{self.path}: topic {topic} already holds {connection.msgtype}, '
                               f'cannot also write {msgtype}')
            return connection
        # rosbags would dump the profile with its own YAML style; rosbag2's exact text is used
        # instead so that the bag is indistinguishable from a recorded one.
        with mock.patch('rosbags.rosbag2.writer.dump_qos_v8', offered_qos_yaml):
            connection = self._writer.add_connection(
                topic, msgtype, typestore=messages.TYPESTORE, offered_qos_profiles=[qos])
        self._connections[key] = connection
        self.counts[topic] = 0
        return connection

    def write_message(self, topic, msgtype, message, log_time_ns, qos=DEFAULT_QOS):
        """
        Write one rosbags message object.

        Parameters
        ----------
        topic
            topic name (absolute, e.g. ``'/tf'``).
        msgtype
            ROS type name, e.g. ``'sensor_msgs/msg/JointState'``.
        message
            rosbags message object of that type.
        log_time_ns
            receive time (int, nanoseconds) used for ordering and replay timing.
        qos
            offered QoS (rosbags ``Qos``) recorded for the topic on first use.

        """
        self.write_raw(topic, msgtype, messages.serialize(message, msgtype), log_time_ns, qos)

    def write_raw(self, topic, msgtype, data, log_time_ns, qos=DEFAULT_QOS):
        """Write already-serialised CDR bytes (as received from rclpy) to ``topic``."""
        if not self._open:
            raise BagError(f'{self.path}: bag is closed')
        connection = self._connection(topic, msgtype, qos)
        self._writer.write(connection, int(log_time_ns), data)
        self.counts[topic] += 1

    def write_tf(self, stamp_ns, transforms, static=False, topic=None, log_time_ns=None):
        """
        Write one TFMessage on ``/tf`` (or ``/tf_static`` when ``static``).

        Parameters
        ----------
        stamp_ns
            stamp (int, nanoseconds).
        transforms
            ``(parent, child, translation (3,) m, rotation xyzw (4,))`` tuples.
        static
            write to ``/tf_static`` with the transient-local profile.
        topic
            override the topic name.
        log_time_ns
            receive time, default ``stamp_ns``.

        """
        topic = topic or ('/tf_static' if static else '/tf')
        qos = TF_STATIC_QOS if static else TF_QOS
        self.write_message(topic, messages.TF_MESSAGE, messages.tf_message(stamp_ns, transforms),
                           stamp_ns if log_time_ns is None else log_time_ns, qos)

    def write_joint_state(self, topic, stamp_ns, names, positions, velocities=None,
                          efforts=None, log_time_ns=None, frame_id=''):
        """
        Write one ``sensor_msgs/JointState``.

        Parameters
        ----------
        topic
            topic name.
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
        log_time_ns
            receive time, default ``stamp_ns``.
        frame_id
            header frame; the synthesis node's output names the body's root,
            ``spine_base_<id>``, so that bodies in one bag can be told apart.

        """
        message = messages.joint_state_message(stamp_ns, names, positions, velocities, efforts,
                                               frame_id)
        self.write_message(topic, messages.JOINT_STATE, message,
                           stamp_ns if log_time_ns is None else log_time_ns)

    def write_markers(self, topic, stamp_ns, markers, log_time_ns=None):
        """Write one ``visualization_msgs/MarkerArray`` built from rosbags Marker objects."""
        self.write_message(topic, messages.MARKER_ARRAY, messages.marker_array_message(markers),
                           stamp_ns if log_time_ns is None else log_time_ns)

    def close(self):
        """Finish the bag (writes the index and ``metadata.yaml``); safe to call twice."""
        if not self._open:
            return
        self._open = False
        with mock.patch('rosbags.rosbag2.writer.dump_qos_v8', offered_qos_yaml):
            self._writer.close()
