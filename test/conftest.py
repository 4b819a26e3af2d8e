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

"""Shared pytest set-up: keep DDS on this machine, a domain per run and per worker."""

import os

from worker_domains import worker_domain

# Discovery never leaves loopback, and parallel runs on one machine do not hear each other.
# Set before any test imports rclpy; an explicit ROS_DOMAIN_ID from the caller wins.
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', str(1 + os.getpid() % 50))
# pytest-xdist workers (gw0, gw1, ...) run side by side: each gets a domain of its own.
# A worker inherits its controller's environment, so ROS_DOMAIN_ID is still the run's here.
os.environ['FINGER_SYNTH_RUN_DOMAIN'] = os.environ['ROS_DOMAIN_ID']
os.environ['ROS_DOMAIN_ID'] = str(worker_domain(int(os.environ['ROS_DOMAIN_ID']),
                                                os.environ.get('PYTEST_XDIST_WORKER', '')))
os.environ.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
# Per-frame numbers and determinism both want one BLAS thread.
for _name in ('OPENBLAS_NUM_THREADS', 'OMP_NUM_THREADS', 'MKL_NUM_THREADS'):
    os.environ.setdefault(_name, '1')

# Fixtures shared by the in-process node tests (test_node_*, test_replay_node).
import pytest  # noqa: E402, I100


def pytest_collection_modifyitems(session, config, items):
    """
    Put the files that hold a slow test first, in their order, the others after.

    With ``-n`` (scripts/run_tests.sh) the workers take whole files in this order: the
    longest files start at once instead of leaving one worker running them alone at the end.
    """
    slow_files = {item.path for item in items if item.get_closest_marker('slow')}
    items.sort(key=lambda item: item.path not in slow_files)


@pytest.fixture
def context():
    """Return an initialised rclpy Context of its own for one test, shut down afterwards."""
    rclpy = pytest.importorskip('rclpy')
    context = rclpy.context.Context()
    rclpy.init(context=context)
    yield context
    rclpy.shutdown(context=context)
