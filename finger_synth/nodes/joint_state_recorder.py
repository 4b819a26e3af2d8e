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
joint_state_recorder: write the JointStates a topic carries to a JSON-lines file (and a bag).

Subscribes to ``topic`` (default ``/finger_joint_states``) and appends every message to
``output`` (format in :mod:`finger_synth.synthesis.recording`); with ``record_bag`` it also
writes them to a rosbag2 directory through :class:`finger_synth.bags.writer.BagRecorder`.
``max_messages`` > 0 ends the node after that many messages (exit code 0), for scripted runs.
"""

import shutil
import sys

from finger_synth.nodes.parameters import declare_parameters
from finger_synth.nodes.runtime import destroyed_on_failure, run_node, spin_until, StartupError
from finger_synth.synthesis.recording import JointStateLog, JointStateRecord
import numpy as np
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

NODE_NAME = 'joint_state_recorder'

# name -> (default, description); launch-file tests read this table.
PARAMETERS = {
    'topic': ('/finger_joint_states', 'sensor_msgs/JointState topic to record'),
    'output': ('joint_states.jsonl', 'JSON-lines file to write (created, overwritten)'),
    'record_bag': ('', 'rosbag2 directory to write as well (empty: none; must not exist)'),
    'max_messages': (0, 'stop after this many messages (0: run until shut down)'),
}

# A deep reliable queue: the recorder should not be the one that loses messages.
RECORD_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)


class JointStateRecorder(Node):
    """Record one JointState topic; see the module docstring."""

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        self.log = self.bag = None  # destroy_node closes them, also when set-up fails
        with destroyed_on_failure(self):
            value = declare_parameters(self, PARAMETERS)
            self.topic = value['topic']
            self.max_messages = int(value['max_messages'])
            if self.max_messages < 0:
                raise StartupError(f'parameter max_messages: expected 0 (no limit) or more, got '
                                   f'{self.max_messages}')
            # The bag first: it refuses an existing directory, whereas opening the log
            # truncates its file, which a failed start must leave as it was.
            if value['record_bag']:
                try:
                    from finger_synth.bags.writer import BagRecorder
                    self.bag = BagRecorder(value['record_bag'])
                except (ImportError, OSError, ValueError) as error:
                    raise StartupError(f"record_bag {value['record_bag']!r}: {error}") from None
            try:
                self.log = JointStateLog(value['output'])
            except OSError as error:
                self._discard_bag()  # made by this start: a retry must not find it in the way
                raise StartupError(f"output {value['output']!r}: {error}") from None
            self.done = False
            self.create_subscription(JointState, self.topic, self._on_state, RECORD_QOS)
            self.get_logger().info(f'recording {self.topic} to {self.log.path}'
                                   + (f' and {self.bag.path}' if self.bag else ''))

    def _on_state(self, msg: JointState):
        if self.done:
            return
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        receive = self.get_clock().now().nanoseconds
        record = JointStateRecord(stamp, receive, msg.header.frame_id, list(msg.name),
                                  np.array(msg.position), np.array(msg.velocity),
                                  np.array(msg.effort))
        if len(record.position) != len(record.name):
            self.get_logger().warning(
                f'{len(record.position)} positions for {len(record.name)} names: '
                'recorded as is', throttle_duration_sec=2.0)
        self.log.write(record)
        if self.bag is not None:
            self.bag.write_joint_state(self.topic, stamp, record.name, record.position,
                                       record.velocity if len(record.velocity) else None,
                                       record.effort if len(record.effort) else None,
                                       log_time_ns=receive, frame_id=record.frame_id)
        if self.max_messages and self.log.count >= self.max_messages:
            self.done = True

    def _discard_bag(self):
        if self.bag is not None:
            self.bag.close()
            shutil.rmtree(self.bag.path, ignore_errors=True)
            self.bag = None

    def close(self):
        """Close the log and the bag (idempotent)."""
        if self.log is not None:
            self.log.close()
        if self.bag is not None:
            self.bag.close()
            self.bag = None

    def destroy_node(self):
        """Close the log and the bag, say how many messages they hold, destroy the node."""
        self.close()
        if self.log is not None:
            self.get_logger().info(f'{self.log.count} messages recorded')
        return super().destroy_node()


def main(args=None) -> int:
    """Record until SIGINT/SIGTERM (or max_messages); return 0, or 1 when it cannot start."""
    return run_node(NODE_NAME, JointStateRecorder, PARAMETERS, args,
                    run=lambda node, stop: spin_until(node, stop, lambda: node.done))


if __name__ == '__main__':
    sys.exit(main())
