#!/usr/bin/env bash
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

# The suite's ROS-free tests against the oldest supported numpy, scipy, scikit-learn and the
# lower bounds of requirements/runtime.txt, in a second environment (.venv-oldest), so that
# the code uses nothing newer than those versions' APIs. ROS is left out: the Jazzy wheels
# need the current numpy, and rclpy's API is not what this checks. Extra arguments go to pytest.
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
venv="$repo/.venv-oldest"
python=${PYTHON:-python3}
say_tag=test-oldest
# shellcheck source=scripts/venv_common.sh
. "$repo/scripts/venv_common.sh"

install_oldest() {
    say 'installing the oldest supported versions'
    # runtime.txt's lower bounds become exact pins.
    sed 's/>=/==/' "$repo/requirements/runtime.txt" > "$venv/lower_bounds.txt"
    pip_quiet --only-binary=:all: -r "$repo/requirements/oldest.txt" -r "$venv/lower_bounds.txt"
}
sync_venv 'numpy, scipy, sklearn, rosbags, dtaidistance, kneed' install_oldest \
    "$repo/requirements/oldest.txt" "$repo/requirements/runtime.txt"
"$venv/bin/python" -c 'import numpy, scipy, sklearn; print("[test-oldest] numpy", numpy.__version__, "scipy", scipy.__version__, "scikit-learn", sklearn.__version__)' >&2
cd "$repo"
# Test files that need rclpy, the messages, the ament linters (directly or through
# finger_synth.nodes) or colcon are left out.
mapfile -t tests < <(grep -LE '^(import|from) (rclpy|[a-z0-9_]+_msgs|ament_|finger_synth\.nodes)|importorskip\(.rclpy.\)|colcon' test/test_*.py)
export OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 MPLBACKEND=Agg
export PYTHONPATH="$repo${PYTHONPATH:+:$PYTHONPATH}"
# shellcheck source=scripts/test_workers.sh
. "$repo/scripts/test_workers.sh"
exec "$venv/bin/python" -m pytest -p no:cacheprovider -n "$(test_workers)" --dist loadfile \
    -m 'not ros and not linter' "${tests[@]}" "$@"
