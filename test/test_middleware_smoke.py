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
The middleware is real: rclpy nodes exchange TFMessage and JointState over Fast DDS.

One node runs in a separate process, so the messages cross a real DDS transport on loopback
(conftest.py keeps discovery on localhost with a per-run ROS_DOMAIN_ID).
"""

import os
import subprocess
import sys
import textwrap
import time

import pytest
import rclpy
import rclpy.executors

PUBLISHER = textwrap.dedent("""
    import sys, time
    import rclpy
    from geometry_msgs.msg import TransformStamped
    from sensor_msgs.msg import JointState
    from tf2_msgs.msg import TFMessage
    rclpy.init()
    node = rclpy.create_node('smoke_publisher')
    tf_pub = node.create_publisher(TFMessage, 'smoke_tf', 10)
    js_pub = node.create_publisher(JointState, 'smoke_joints', 10)
    deadline = time.monotonic() + 20.0
    i = 0
    while time.monotonic() < deadline:
        t = TransformStamped()
        t.header.frame_id = 'kinect_sensor'
        t.child_frame_id = 'wrist_right_1'
        t.transform.translation.x = 0.25 + i
        t.transform.rotation.w = 1.0
        tf_pub.publish(TFMessage(transforms=[t]))
        js_pub.publish(JointState(name=['rh_index_pip'], position=[0.5 + i]))
        i += 1
        time.sleep(0.05)
""")


def test_rmw_is_fast_dds():
    from rclpy.utilities import get_rmw_implementation_identifier
    assert get_rmw_implementation_identifier() == 'rmw_fastrtps_cpp'


def test_tf_message_and_joint_state_cross_processes_over_dds():
    from sensor_msgs.msg import JointState
    from tf2_msgs.msg import TFMessage

    publisher = subprocess.Popen([sys.executable, '-c', PUBLISHER], env=dict(os.environ))
    context = rclpy.context.Context()
    rclpy.init(context=context)
    try:
        node = rclpy.create_node('smoke_subscriber', context=context)
        received = {'tf': [], 'js': []}
        node.create_subscription(TFMessage, 'smoke_tf', received['tf'].append, 10)
        node.create_subscription(JointState, 'smoke_joints', received['js'].append, 10)
        executor = rclpy.executors.SingleThreadedExecutor(context=context)
        executor.add_node(node)
        deadline = time.monotonic() + 20.0
        while (len(received['tf']) < 3 or len(received['js']) < 3) and \
                time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
        assert publisher.poll() is None, 'publisher process died'
        assert len(received['tf']) >= 3 and len(received['js']) >= 3, received
        transform = received['tf'][-1].transforms[0]
        assert transform.child_frame_id == 'wrist_right_1'
        assert transform.header.frame_id == 'kinect_sensor'
        assert transform.transform.translation.x % 1.0 == pytest.approx(0.25)
        joints = received['js'][-1]
        assert list(joints.name) == ['rh_index_pip']
        assert joints.position[0] % 1.0 == pytest.approx(0.5)
        executor.shutdown()
        node.destroy_node()
    finally:
        rclpy.shutdown(context=context)
        publisher.kill()
        publisher.wait(timeout=10)
