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

"""The ROS domain of each pytest-xdist worker (imported by conftest.py before any test)."""

DOMAINS = 50  # this suite's domains are 1 to 50 (benchmarks use 51 to 101)
_STEP = 13  # prime to DOMAINS: workers 0 to DOMAINS - 1 of one run all get distinct domains


def worker_domain(run_domain: int, worker: str) -> int:
    """
    Return the ROS_DOMAIN_ID for ``worker`` ('gw0', 'gw1', ... or '' outside xdist).

    ``run_domain`` (1 to 50) is the run's own domain, which worker gw0 and a run without
    workers keep. Workers of one run must not share a domain: a node of one would answer
    another's test (a subscriber counted, a topic heard twice).
    """
    if not (worker.startswith('gw') and worker[2:].isdigit()):
        return run_domain
    return 1 + (run_domain - 1 + _STEP * int(worker[2:])) % DOMAINS
