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

"""Each pytest-xdist worker of one run gets a ROS domain of its own, within the suite's range."""

import os

import pytest
from worker_domains import DOMAINS, worker_domain


@pytest.mark.parametrize('run_domain', [1, 7, 25, 49, 50])
def test_workers_of_one_run_get_distinct_domains_in_range(run_domain):
    domains = [worker_domain(run_domain, f'gw{i}') for i in range(DOMAINS)]
    assert domains[0] == run_domain
    assert len(set(domains)) == DOMAINS
    assert min(domains) == 1 and max(domains) == DOMAINS


def test_outside_xdist_the_run_keeps_its_domain():
    assert worker_domain(12, '') == 12
    assert worker_domain(12, 'master') == 12


def test_this_process_runs_on_its_workers_domain():
    worker = os.environ.get('PYTEST_XDIST_WORKER', '')
    domain = int(os.environ['ROS_DOMAIN_ID'])
    assert 1 <= domain <= DOMAINS
    assert domain == worker_domain(int(os.environ['FINGER_SYNTH_RUN_DOMAIN']), worker)
