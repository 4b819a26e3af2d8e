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
finger_synth_node: synthesise finger JointStates from the bridge's skeleton TF.

Subscribes to ``/tf`` (read raw, :mod:`finger_synth.nodes.tf_cdr`) and publishes, per body and
input frame and with the input's stamp, one ``sensor_msgs/JointState`` on ``<output_topic>``
(``lh_*`` then ``rh_*``, ``frame_id`` ``<prefix>spine_base_<id>``; pre-serialised,
:class:`~finger_synth.nodes.finger_messages.JointStateBytes`), also on
``<output_topic>/body_<id>`` with ``per_body_topics``, and a status on ``<status_topic>`` at
most ``status_rate`` times a second per body and on every mode change
(:mod:`finger_synth.synthesis.status`). It spins on rclpy's events executor where there is one.

All the logic is in :mod:`finger_synth.synthesis` (no ROS there; parameters, model loading and
the hands fallback in :mod:`finger_synth.synthesis.parameters`); this node converts messages,
sets a timer to when quiet bodies are due (:mod:`~finger_synth.nodes.due_timer`), logs
(throttled) and publishes. What cannot start (model file, parameter) exits with code 1.
"""

import sys
import time

from diagnostic_msgs.msg import DiagnosticArray
from finger_synth.nodes.due_timer import DueTimer
from finger_synth.nodes.finger_messages import BodyOutputs, status_message
from finger_synth.nodes.parameters import declare_parameters, resolve_package_uri
from finger_synth.nodes.runtime import (destroyed_on_failure, fastest_executor, run_node,
                                        spin_until, StartupError)
from finger_synth.nodes.tf_cdr import read_tf
from finger_synth.nodes.tf_qos import JOINT_STATE_QOS, TF_QOS
from finger_synth.sensor.throttle import LogThrottle
from finger_synth.synthesis.body import NoticeKind
from finger_synth.synthesis.parameters import (PARAMETERS, SetupError,
                                               synthesizer_from_parameters)
from finger_synth.synthesis.status import StatusThrottle
import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState
from tf2_msgs.msg import TFMessage

NODE_NAME = 'finger_synth_node'

# Not GAP_RESET: two sources publishing one body reset it every frame (a throttled warning).
_INFO_KINDS = {NoticeKind.NEW_BODY, NoticeKind.LOST, NoticeKind.DROPPED}


class FingerSynthNode(Node):
    """TF in, finger JointStates and status out; see the module docstring."""

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        self._bag = None  # destroy_node closes it, also when set-up fails
        with destroyed_on_failure(self):
            values = declare_parameters(self, PARAMETERS)
            try:
                urdf = resolve_package_uri(values['urdf_path'])
                self.synthesizer, note = synthesizer_from_parameters(values, urdf)
                self._status_due = StatusThrottle(values['status_rate'])
            except SetupError as error:
                raise StartupError(str(error)) from None
            except ValueError as error:
                raise StartupError(f'bad parameter: {error}') from None
            if note:
                self.get_logger().warning(note)
            self.sensor_frame = values['sensor_frame']
            self.prefix = values['frame_prefix']
            self.output_topic = values['output_topic']
            self.per_body_topics = bool(values['per_body_topics'])
            self._throttle = LogThrottle(values['warn_period'], self.get_logger().warning)
            self._bag = self._open_bag(values['record_bag'])
            self._publisher = self.create_publisher(JointState, self.output_topic, JOINT_STATE_QOS)
            self._bodies = BodyOutputs(self, self.output_topic, JOINT_STATE_QOS, self.prefix)
            self._status = self.create_publisher(DiagnosticArray, values['status_topic'], 10)
            # Raw: the bytes are read by tf_cdr, ten times faster than rclpy's deserialisation.
            self.create_subscription(TFMessage, '/tf', self._on_tf, TF_QOS, raw=True)
            # Healthy bodies cost the timer no wake-ups: it fires when tick has work.
            self._fallback_ns = int(round(1e9 / values['fallback_rate']))
            self._timer = DueTimer(self, self._on_timer)
            self.published = 0
            shares = ', '.join(f'{side} {share:.2f} ({how})' for side, (share, how)
                               in self.synthesizer.readout_shares().items())
            self.get_logger().info(
                f"model {values['model_path']} (ridge share {shares}); listening to /tf under "
                f"'{self.sensor_frame}', publishing {self.output_topic}")

    # -- set-up ---------------------------------------------------------------------------
    def _open_bag(self, path):
        if not path:
            return None
        try:
            from finger_synth.bags.writer import BagRecorder
            return BagRecorder(path)
        except (ImportError, OSError, ValueError) as error:
            raise StartupError(f'record_bag {path!r}: {error}') from None

    # -- callbacks ------------------------------------------------------------------------
    def _on_tf(self, data: bytes):
        self._run(lambda now_ns, deliver: self.synthesizer.process(read_tf(data), now_ns,
                                                                   deliver),
                  'TF message skipped', sooner_only=True)

    def _on_timer(self):
        self._run(self.synthesizer.tick, 'tick failed', sooner_only=False)

    def _run(self, work, failure: str, sooner_only: bool):
        """Run ``work(now_ns, deliver)``, publish what it delivers, then set the timer."""
        started, statuses = time.perf_counter(), DiagnosticArray()
        now_ns = self.get_clock().now().nanoseconds
        try:
            # Absurd numbers (inf, 1e300) are input faults the core turns into invalid frames;
            # numpy's warnings about them would only flood the log.
            with np.errstate(all='ignore'):
                step = work(now_ns, lambda result: self._send(result, started, statuses))
        except Exception as error:  # noqa: B902 - the node must outlive any bad input or state
            self._throttle.report('internal', f'{failure}: {type(error).__name__}: {error}')
        else:
            self._finish(step, statuses)
        self._schedule_tick(now_ns, sooner_only)
        self._throttle.flush()  # what a burst of bad input held back, once its period is over

    def _schedule_tick(self, now_ns: int, sooner_only: bool):
        due_ns = now_ns + self._fallback_ns  # if the synthesizer cannot say
        try:
            due_ns = self.synthesizer.next_tick_ns(now_ns, self._fallback_ns)
        except Exception as error:  # noqa: B902 - the node must outlive any bad state
            self._throttle.report('internal',
                                  f'next tick unknown: {type(error).__name__}: {error}')
        self._timer.schedule(due_ns, sooner_only)

    # -- output ---------------------------------------------------------------------------
    def _send(self, result, started: float, statuses: DiagnosticArray):
        """Publish one body's JointState now; add its status to the call's ``statuses``."""
        message = self._bodies.message(result.body_id, result.names)
        data = message.fill(result.stamp_ns, result.positions)
        self._publisher.publish(data)
        if self.per_body_topics:
            self._bodies.publisher(result.body_id).publish(data)
        self.published += 1
        if self._bag is not None:
            self._bag.write_joint_state(self.output_topic, result.stamp_ns, message.names,
                                        result.positions,
                                        log_time_ns=self.get_clock().now().nanoseconds,
                                        frame_id=message.frame_id)
        now = time.perf_counter()
        if self._status_due.due(result, now):
            statuses.status.append(status_message(result, now - started))

    def _finish(self, step, statuses: DiagnosticArray):
        """Log the call's notices and publish the statuses its results gathered."""
        for notice in step.notices:
            self._report(notice)
        if statuses.status:
            statuses.header.stamp = self.get_clock().now().to_msg()
            self._status.publish(statuses)

    def _report(self, notice):
        who = f'body {notice.body_id}: ' if notice.body_id >= 0 else ''
        text = f'{who}{notice.kind.value}: {notice.detail}'
        if notice.kind is NoticeKind.DROPPED:
            self._bodies.forget(notice.body_id)
            self._status_due.forget(notice.body_id)
        if notice.kind in _INFO_KINDS:
            self.get_logger().info(text)
        else:
            self._throttle.report(notice.kind, text)

    def close(self):
        """Finish the bag, if recording (idempotent)."""
        if self._bag is not None:
            self._bag.close()
            self._bag = None

    def destroy_node(self):
        """Finish the bag, then destroy the node."""
        self.close()
        return super().destroy_node()


def main(args=None) -> int:
    """Run the node until SIGINT/SIGTERM; return 0, or 1 when it cannot start."""
    return run_node(NODE_NAME, FingerSynthNode, PARAMETERS, args,
                    run=lambda node, stop: spin_until(node, stop,
                                                      executor_class=fastest_executor))


if __name__ == '__main__':
    sys.exit(main())
