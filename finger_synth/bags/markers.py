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
The bridge's skeleton markers and tracking report, built without rclpy for bags.

Same content as ``kinect_bridge`` publishes (bones as one LINE_LIST in namespace ``bones``,
joints as one SPHERE_LIST in ``joints`` with inferred joints in orange, marker id = body id,
per-body colour and lifetime; the tracking states as a DiagnosticArray), from the same
pure functions of :mod:`finger_synth.sensor.tf_layout`, so markers and TF frames coincide.
"""

from finger_synth.bags import messages
from finger_synth.sensor.kinect import TrackingState
from finger_synth.sensor.tf_layout import (BODY_COLOURS, BONE_WIDTH, INFERRED_COLOUR,
                                           JOINT_DIAMETER, MARKER_LIFETIME_S, skeleton_lines,
                                           tracking_key_values)
import numpy as np

DIAGNOSTIC_OK = 0
DIAGNOSTIC_WARN = 1


def skeleton_markers(stamp_ns, frame, sensor_frame):
    """
    Build the bridge's two markers of one body.

    Parameters
    ----------
    stamp_ns
        header stamp (int, nanoseconds), the TF stamp.
    frame
        the body's SensorFrame (Kinect camera space).
    sensor_frame
        frame the markers are expressed in (REP 103 sensor frame).

    Returns
    -------
    list of two rosbags Marker objects (bones, joints).

    """
    bones, joints, states = skeleton_lines(frame)
    colour = BODY_COLOURS[frame.body_id % len(BODY_COLOURS)] + (1.0,)
    colours = [INFERRED_COLOUR if s == TrackingState.INFERRED else colour for s in states]
    return [
        messages.marker(stamp_ns, sensor_frame, 'bones', frame.body_id,
                        messages.MARKER_LINE_LIST, bones.reshape(-1, 3), BONE_WIDTH, colour,
                        MARKER_LIFETIME_S),
        messages.marker(stamp_ns, sensor_frame, 'joints', frame.body_id,
                        messages.MARKER_SPHERE_LIST, np.reshape(joints, (-1, 3)),
                        JOINT_DIAMETER, colour, MARKER_LIFETIME_S, colours=colours),
    ]


def tracking_status(frame, n_transforms):
    """
    Return the bridge's tracking report of one body as a DiagnosticStatus tuple.

    Parameters
    ----------
    frame
        the body's SensorFrame.
    n_transforms
        number of its joints on TF.

    Returns
    -------
    ``(level, name, message, hardware_id, [(snake_joint, state), ...])`` for
    :func:`finger_synth.bags.messages.diagnostic_array_message`.

    """
    pairs = tracking_key_values(frame)
    inferred = sum(value == 'inferred' for _, value in pairs)
    return (DIAGNOSTIC_OK if inferred == 0 else DIAGNOSTIC_WARN, f'body_{frame.body_id}',
            f'{n_transforms} joints on TF, {inferred} inferred', str(frame.body_id), pairs)
