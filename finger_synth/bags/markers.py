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
The skeleton as RViz markers: bones as one LINE_LIST, joints as one SPHERE_LIST, per body.

Built from the very transforms that go on ``/tf`` (the bridge's conversion,
:func:`finger_synth.sensor.tf_layout.skeleton_transforms`), so markers and TF frames always
coincide; a bone is drawn only when both of its joints are present (tracked or inferred).
Pure Python on the rosbags message types; the bridge node builds the same picture with rclpy.
"""

from finger_synth.bags import messages
from finger_synth.sensor.kinect import PARENT
from finger_synth.sensor.tf_layout import parse_joint_frame
import numpy as np

BONE_COLOUR = (0.2, 0.7, 1.0, 1.0)
JOINT_COLOUR = (1.0, 0.6, 0.1, 1.0)
BONE_WIDTH = 0.02  # metres
JOINT_DIAMETER = 0.05  # metres


def skeleton_markers(stamp_ns, transforms, body_id, prefix='', lifetime_s=0.25):
    """
    Build the markers of one body from its TF transforms.

    Parameters
    ----------
    stamp_ns
        header stamp (int, nanoseconds), the TF stamp.
    transforms
        the body's ``(sensor_frame, joint_frame, translation (3,) m, rotation (4,))`` list.
    body_id
        body whose joints to draw; marker ids are ``body_id * 2`` (bones) and
        ``body_id * 2 + 1`` (joints).
    prefix
        the joint frame prefix of the TF layout.
    lifetime_s
        seconds a marker stays without an update (a lost body disappears).

    Returns
    -------
    list of two rosbags Marker objects (namespaces ``skeleton_bones``, ``skeleton_joints``),
    expressed in the sensor frame; empty when the body has no joint.

    """
    points = {}
    frame_id = ''
    for parent, child, translation, _ in transforms:
        parsed = parse_joint_frame(child, prefix)
        if parsed is None or parsed[1] != int(body_id):
            continue
        points[parsed[0]] = np.asarray(translation, dtype=float)
        frame_id = parent
    if not points:
        return []
    bones = []
    for joint, point in sorted(points.items()):
        parent = int(PARENT[joint])
        if parent >= 0 and parent in points:
            bones.extend([points[parent], point])
    joints = [points[j] for j in sorted(points)]
    body_id = int(body_id)
    return [
        messages.marker(stamp_ns, frame_id, 'skeleton_bones', body_id * 2,
                        messages.MARKER_LINE_LIST, np.reshape(bones, (-1, 3)), BONE_WIDTH,
                        BONE_COLOUR, lifetime_s),
        messages.marker(stamp_ns, frame_id, 'skeleton_joints', body_id * 2 + 1,
                        messages.MARKER_SPHERE_LIST, np.reshape(joints, (-1, 3)),
                        JOINT_DIAMETER, JOINT_COLOUR, lifetime_s),
    ]
