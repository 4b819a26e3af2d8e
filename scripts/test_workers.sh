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

# Sourced by run_tests.sh and test_oldest.sh (not run): how many pytest-xdist workers the suite
# runs on. Two where there are two cores (more workers start more ROS graphs side by side than
# the suite's timing tests are measured for), none on one core; TEST_WORKERS chooses, 0 runs
# the suite in one process. Each worker takes whole files (--dist loadfile), so that a file's
# module fixtures are built once; conftest.py gives each worker a ROS domain of its own.
test_workers() {
    local cores
    cores=$(env -u OMP_NUM_THREADS -u OMP_THREAD_LIMIT nproc)  # nproc obeys OMP_NUM_THREADS
    echo "${TEST_WORKERS:-$(( cores < 2 ? 0 : 2 ))}"
}
