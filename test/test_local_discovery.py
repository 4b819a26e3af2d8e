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

"""The demo and the benchmark keep discovery local with the variable their distro reads."""

from finger_synth.nodes.local_discovery import keep_discovery_local
import pytest


@pytest.mark.parametrize('distro', ['humble', 'Humble', 'foxy'])
def test_humble_gets_localhost_only(distro):
    environ = {'ROS_DISTRO': distro}
    assert keep_discovery_local(environ) == 'ROS_LOCALHOST_ONLY'
    assert environ == {'ROS_DISTRO': distro, 'ROS_LOCALHOST_ONLY': '1'}


@pytest.mark.parametrize('distro', [None, 'jazzy', 'iron', 'rolling'])
def test_newer_or_unnamed_distros_get_the_discovery_range(distro):
    environ = {} if distro is None else {'ROS_DISTRO': distro}
    assert keep_discovery_local(environ) == 'ROS_AUTOMATIC_DISCOVERY_RANGE'
    assert environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    assert 'ROS_LOCALHOST_ONLY' not in environ  # deprecated there, and warned of by rcl


def test_a_choice_the_caller_made_is_kept():
    environ = {'ROS_DISTRO': 'humble', 'ROS_LOCALHOST_ONLY': '0'}
    keep_discovery_local(environ)
    assert environ['ROS_LOCALHOST_ONLY'] == '0'
    environ = {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET'}
    keep_discovery_local(environ)
    assert environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'SUBNET'
