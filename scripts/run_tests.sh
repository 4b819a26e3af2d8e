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

# The test command: set up .venv if needed, then run the whole suite in it.
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
"$repo/scripts/setup_env.sh"
# DDS stays on this machine, and each run gets a domain of its own.
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-$(( ($$ % 50) + 1 ))}
export OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
export MPLBACKEND=Agg
cd "$repo"
echo "[test] ROS_DOMAIN_ID=$ROS_DOMAIN_ID, discovery LOCALHOST" >&2
# shellcheck source=scripts/test_workers.sh
. "$repo/scripts/test_workers.sh"
exec "$repo/.venv/bin/python" -m pytest -n "$(test_workers)" --dist loadfile "$@"
