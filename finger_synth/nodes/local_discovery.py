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
Keep DDS discovery on this machine, in the way the ROS distribution in use reads.

From Iron on, rcl reads ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` (and warns that
``ROS_LOCALHOST_ONLY`` is deprecated); Humble's rcl reads only ``ROS_LOCALHOST_ONLY=1`` and
ignores the other, so a demo or benchmark started there would discover over the network.
No rclpy import here: the variables must be set before rcl starts.
"""

import os

# Distributions whose rcl knows only ROS_LOCALHOST_ONLY (named in ROS_DISTRO by setup.bash).
LOCALHOST_ONLY_DISTROS = ('foxy', 'galactic', 'humble')


def keep_discovery_local(environ=os.environ) -> str:
    """
    Set the variable that keeps discovery on loopback, unless the caller set it already.

    ``environ`` is the environment to change (default ``os.environ``). Returns the name of
    the variable that applies: ``ROS_LOCALHOST_ONLY`` (set to ``1``) where ``ROS_DISTRO`` is
    Humble or older, else ``ROS_AUTOMATIC_DISCOVERY_RANGE`` (set to ``LOCALHOST``; an install
    without ``ROS_DISTRO``, such as the PyPI wheels, is taken as a newer one).
    """
    if environ.get('ROS_DISTRO', '').strip().lower() in LOCALHOST_ONLY_DISTROS:
        environ.setdefault('ROS_LOCALHOST_ONLY', '1')
        return 'ROS_LOCALHOST_ONLY'
    environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    return 'ROS_AUTOMATIC_DISCOVERY_RANGE'
