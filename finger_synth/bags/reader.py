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

"""Read rosbag2 directories (any storage and version ``rosbags`` supports) without rclpy."""

from dataclasses import dataclass
from pathlib import Path

from finger_synth.bags import messages
from finger_synth.bags.writer import BagError
from rosbags.rosbag2 import Reader
from rosbags.rosbag2.errors import ReaderError
import yaml


@dataclass
class TopicSummary:
    """One topic of a bag: type, message count and the offered QoS profiles (rosbags Qos)."""

    name: str
    msgtype: str
    count: int
    qos: list


@dataclass
class BagInfo:
    """What a bag holds: ``topics`` by name, first/last receive time (ns), storage id."""

    path: Path
    storage: str
    version: int
    start_ns: int
    end_ns: int
    message_count: int
    topics: dict


@dataclass
class BagMessage:
    """One message as stored: topic, ROS type, receive time (ns) and CDR bytes."""

    topic: str
    msgtype: str
    log_time_ns: int
    data: bytes

    def decode(self):
        """Return the rosbags message object."""
        return messages.deserialize(self.data, self.msgtype)


def _open(path):
    path = Path(path)
    if not path.exists():
        raise BagError(f'{path}: no such directory')
    if not (path / 'metadata.yaml').is_file():
        raise BagError(f'{path}: not a rosbag2 directory (no metadata.yaml)')
    try:
        reader = Reader(path)
        reader.open()
    except ReaderError as error:
        raise BagError(f'{path}: {error}') from None
    return reader


def bag_info(path):
    """
    Return the :class:`BagInfo` of the bag directory ``path``.

    Raises
    ------
    BagError
        not a bag, or unreadable; names the path.

    """
    reader = _open(path)
    try:
        topics = {}
        for connection in reader.connections:
            summary = topics.setdefault(connection.topic, TopicSummary(
                connection.topic, connection.msgtype, 0, []))
            summary.count += connection.msgcount
            summary.qos.extend(connection.ext.offered_qos_profiles)
        # rosbags does not expose these two fields; they are plain keys of metadata.yaml.
        metadata = yaml.safe_load((Path(path) / 'metadata.yaml').read_text())
        information = metadata['rosbag2_bagfile_information']
        storage = str(information['storage_identifier'])
        version = int(information['version'])
        return BagInfo(Path(path), storage, version, reader.start_time, reader.end_time,
                       reader.message_count, topics)
    finally:
        reader.close()


def read_bag(path, topics=None):
    """
    Yield every :class:`BagMessage` of the bag in receive-time order.

    Parameters
    ----------
    path
        bag directory.
    topics
        optional iterable of topic names to keep (none of them in the bag: nothing).

    Raises
    ------
    BagError
        not a bag, or unreadable; names the path.

    """
    reader = _open(path)
    try:
        wanted = None if topics is None else set(topics)
        connections = [c for c in reader.connections if wanted is None or c.topic in wanted]
        if wanted is not None and not connections:
            return  # an empty list would mean every connection to the reader
        try:
            for connection, log_time_ns, data in reader.messages(connections=connections):
                yield BagMessage(connection.topic, connection.msgtype, int(log_time_ns),
                                 bytes(data))
        except ReaderError as error:
            raise BagError(f'{path}: {error}') from None
    finally:
        reader.close()
