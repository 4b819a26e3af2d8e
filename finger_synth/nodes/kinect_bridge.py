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
kinect_bridge: publish tracked bodies from a skeleton source as TF, markers and tracking state.

Per sensor frame (all messages with the sensor frame's stamp):

- ``/tf`` (tf2_msgs/TFMessage, reliable, depth 100), ONE message for all bodies:
  ``<sensor_frame> -> <frame_prefix><snake_joint>_<body_id>`` for every tracked or inferred
  joint (:func:`finger_synth.sensor.tf_layout.skeleton_transforms`), untracked ones left out.
- ``<tracking_topic>`` (default ``body_tracking``, diagnostic_msgs/DiagnosticArray), one
  message per body: a status ``name`` ``body_<id>``, ``hardware_id`` the id, ``values`` one
  KeyValue per joint (``<snake_joint>``: ``tracked`` | ``inferred`` | ``not_tracked``); the
  header stamp equals the TF stamp (:func:`~finger_synth.sensor.tf_layout.tracking_key_values`).
- ``<marker_topic>`` (default ``skeleton_markers``, visualization_msgs/MarkerArray): per body
  a LINE_LIST of bones and a SPHERE_LIST of joints (inferred joints orange), lifetime 0.3 s,
  at most ``marker_rate`` times a second.

Once, on ``/tf_static`` (transient local, depth 1, one message): the sensor mount
``<mount_parent_frame> -> <sensor_frame>`` and, for each id k in ``hand_body_ids``, the hand
URDF attachment ``<sensor_frame> -> body_k/hands_root``, ``<prefix>wrist_left_k ->
body_k/lh_mount`` and ``<prefix>wrist_right_k -> body_k/rh_mount`` (identity; urdf/hands.urdf).

Stamps (``time_mode``): ``sensor`` keeps the source's own clock, anchored to ROS time at the
first frame (lowered onto one more than 1 ms earlier in the first second), re-anchored when
it runs backwards or drifts over ``max_clock_offset`` from now(); clockless sources (osc,
json_stream without ``t``) are stamped with now() on receipt, and azure_kinect keeps the
driver's stamps; ``receipt`` stamps everything with now(). Decisions are in sources.bridge,
the layout in :mod:`finger_synth.sensor.tf_layout`; this node converts and publishes. Bad
input (and bodies beyond ``max_bodies``) is dropped with a throttled warning; the node exits
with code 1 only when its source cannot start (bad parameter, unreadable file, port in use).
"""

import sys

from diagnostic_msgs.msg import DiagnosticArray
from finger_synth.corpus.generator import take_provider
from finger_synth.nodes.parameters import declare_parameters
from finger_synth.nodes.runtime import destroyed_on_failure, run_node, StartupError
from finger_synth.nodes.skeleton_messages import SkeletonMessages, transform_msg
from finger_synth.nodes.tf_qos import TF_QOS, TF_STATIC_QOS
from finger_synth.sensor.tf_layout import hand_mount_transforms, mount_transform
from finger_synth.sensor.throttle import LogThrottle
from finger_synth.sources.azure_kinect import MarkerFields
from finger_synth.sources.base import SourceError
from finger_synth.sources.bridge import (BodyRegistry, FrameStamper, group_by_time,
                                         listening_address, PARAMETERS, poll_period, RateGate,
                                         start_source)
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from rclpy.time import Time
from tf2_msgs.msg import TFMessage
from visualization_msgs.msg import Marker, MarkerArray

NODE_NAME = 'kinect_bridge'


class KinectBridge(Node):
    """Skeleton source in, TF, tracking state and markers out; see the module docstring."""

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        self.source = None  # destroy_node closes it, also when set-up fails
        with destroyed_on_failure(self):
            self.values = v = declare_parameters(self, PARAMETERS)
            self.sensor_frame = v['sensor_frame']
            self.prefix = v['frame_prefix']
            self.throttle = LogThrottle(v['warn_period'], self.get_logger().warning)
            self.frames_published = 0
            # Cached messages per body, freed when the registry forgets the body.
            self.messages = SkeletonMessages(self.sensor_frame, self.prefix)
            self.bodies = BodyRegistry()
            self._marker_gate = RateGate(v['marker_rate'])
            self._tf = self.create_publisher(TFMessage, '/tf', TF_QOS)
            self._tf_static = self.create_publisher(TFMessage, '/tf_static', TF_STATIC_QOS)
            self._tracking = self.create_publisher(DiagnosticArray, v['tracking_topic'], 10)
            self._markers = (self.create_publisher(MarkerArray, v['marker_topic'], 10)
                             if v['publish_markers'] else None)
            try:
                # Sources throttle their own reports; they log straight to this node's logger.
                self.source = start_source(v, self.get_logger().warning,
                                           provide_take=take_provider)
            except SourceError as error:
                raise StartupError(str(error)) from None
            self.stamper = FrameStamper(v['time_mode'], self.source.time_base,
                                        v['max_clock_offset'])
            self._publish_static()
            if v['source'] == 'azure_kinect':
                self.create_subscription(MarkerArray, v['azure_topic'], self._on_azure,
                                         qos_profile_sensor_data)
            else:
                self.create_timer(poll_period(self.source, v['source']), self._on_timer)
            where, exposed = listening_address(self.source, v['source'])
            if exposed:
                self.get_logger().warning(f'listening{where}: reachable from the network')
            self.get_logger().info(f"source '{v['source']}'{where}; publishing /tf under "
                                   f"'{self.sensor_frame}'")

    @property
    def dropped(self) -> int:
        """Return how many inputs were dropped so far (source and node)."""
        return self.source.throttle.dropped + self.throttle.dropped

    def _publish_static(self) -> None:
        v, stamp = self.values, self.get_clock().now().to_msg()
        transforms = ([mount_transform(v['mount_parent_frame'], self.sensor_frame,
                                       v['mount_xyz'], v['mount_rpy'])]
                      if v['mount_parent_frame'] else [])
        for body_id in v['hand_body_ids']:
            transforms += hand_mount_transforms(self.sensor_frame, body_id, self.prefix)
        if transforms:
            self._tf_static.publish(TFMessage(transforms=[transform_msg(*t, stamp)
                                                          for t in transforms]))

    # -- frames ---------------------------------------------------------------------------
    def _on_timer(self) -> None:
        for throttle in (self.throttle, self.source.throttle):
            throttle.flush()  # what a burst of bad input held back, once its period is over
        try:
            frames = self.source.poll()
        except Exception as error:  # noqa: B902 - a source fault must not end the node
            self.throttle.drop(f'source poll failed: {type(error).__name__}: {error}')
            return
        self.publish_frames(frames)

    def _on_azure(self, msg: MarkerArray) -> None:
        markers = [MarkerFields(m.id, m.action == Marker.ADD, m.pose.position.x,
                                m.pose.position.y, m.pose.position.z, m.header.stamp.sec,
                                m.header.stamp.nanosec, m.header.frame_id)
                   for m in msg.markers]
        try:
            self.source.handle_marker_array(markers)
        except Exception as error:  # noqa: B902 - bad input must not end the node
            self.throttle.drop(f'azure markers: {type(error).__name__}: {error}')
        self.publish_frames(self.source.poll())

    def publish_frames(self, frames) -> None:
        """Publish TF, tracking state and markers for frames from the source, oldest first."""
        if not frames:
            return
        now = self.get_clock().now().nanoseconds * 1e-9
        due = self._markers is not None and self._marker_gate.due(now)
        markers = MarkerArray() if due else None
        for when, bodies in group_by_time(frames, self.values['max_bodies'], self.throttle.drop):
            stamp = Time(nanoseconds=round(self.stamper.stamp(when, now) * 1e9)).to_msg()
            transforms, tracking = [], []
            for frame in bodies:
                for evicted in self.bodies.seen(frame.body_id, now):
                    self.messages.forget(evicted)
                try:
                    self._add_body(frame, stamp, transforms, tracking, markers)
                except Exception as error:  # noqa: B902 - one bad frame must not end the node
                    self.throttle.drop(f'body {frame.body_id}: {type(error).__name__}: '
                                       f'{error}')
            if transforms:
                # All bodies of a sensor frame in one message: one callback downstream.
                self._tf.publish(TFMessage(transforms=transforms))
            for msg in tracking:
                self._tracking.publish(msg)
        if markers is not None and markers.markers:
            self._markers.publish(markers)
        for body_id in self.bodies.expire(now):
            self.messages.forget(body_id)

    def _add_body(self, frame, stamp, transforms, tracking, markers) -> None:
        tf = self.messages.tf(frame, stamp)
        if tf is None:
            return
        tracking.append(self.messages.tracking(frame, stamp, len(tf.transforms)))
        transforms.extend(tf.transforms)
        self.frames_published += 1
        if markers is not None:
            markers.markers.extend(self.messages.markers(frame, stamp))

    def destroy_node(self):
        """Close the source, then the node."""
        if self.source is not None:
            self.source.close()
        return super().destroy_node()


def main(args=None) -> int:
    """Run the bridge until SIGINT/SIGTERM; return 0, or 1 when it cannot start."""
    return run_node(NODE_NAME, KinectBridge, PARAMETERS, args)


if __name__ == '__main__':
    sys.exit(main())
