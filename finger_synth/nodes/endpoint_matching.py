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
Whether the DDS endpoints of a test or benchmark graph are matched yet, on Humble and Jazzy.

A writer sends nothing to a reader it has not matched, so a probe that starts sending on
discovery alone loses its first frames on a loaded machine.
"""

import time


def matched_publishers(node, subscription) -> int:
    """
    Return how many publishers ``subscription`` (of ``node``) is matched with.

    Humble's Subscription has no ``get_publisher_count`` (rclpy 4.0 added it): there the
    count of publishers discovered on its topic stands in, which can run ahead of matching by
    a moment (``wait_matched``'s ``settle`` covers that).
    """
    count = getattr(subscription, 'get_publisher_count', None)
    if count is not None:
        return count()
    return node.count_publishers(subscription.topic_name)


def wait_matched(probe, timeout=30.0, settle=0.25) -> bool:
    """
    Wait until the node's /tf reader and JointState writer are matched with the probe's.

    Matched, not only discovered: a writer sends nothing to a reader it has not matched yet
    (the first frames of a loaded machine were lost that way). ``settle`` seconds more let
    the writer's side of the match catch up with the reader's.
    """
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        writers = [matched_publishers(probe.node, s) for s in probe.node.subscriptions
                   if s.topic_name == '/finger_joint_states']
        if probe.tf.get_subscription_count() > 0 and writers and min(writers) > 0:
            time.sleep(settle)
            return True
        time.sleep(0.05)
    return False
