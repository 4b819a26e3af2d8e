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
The README cannot drift from the code: its commands run, in order, in a scratch clone.

Every line of the README's ``sh`` code blocks is a command a newcomer would type. They run in
a clone of this checkout (committed and uncommitted files alike) that shares this
environment's ``.venv``, with the environment active, as the README says. Commands whose full
run belongs to a command rather than a test run in a reduced mode (``REDUCED`` below); each
reduction only adds or narrows options, so the command as written must still parse.
"""

import os
from pathlib import Path
import re
import shutil
import subprocess

import pytest

REPO = Path(__file__).resolve().parents[1]
README = REPO / 'README.md'

# (pattern in the README command, replacement): the reduced mode of each long command.
REDUCED = [
    (r'^make demo$', 'make demo DEMO_ARGS=--quick'),
    (r'^make test$', 'make test TEST_ARGS=test/test_layering.py'),
    (r'corpus --out out/corpus --seed 0$',
     'corpus --out out/corpus --seed 0 --takes 3 --freeform 0'),
    (r'--protocol loo', '--protocol kfold:2 --tune none --no-baselines --hands right'),
    (r'evaluate-suite --out out/suite$',
     'evaluate-suite --out out/suite --reduced --seeds 0 --styles solo --no-baselines'),
    # Real captures are not part of a checkout: one generated take stands in for them.
    (r'PATH/TO/real-mocap --protocol blocks:4', 'out/corpus/rep01.bvh --protocol blocks:2 '
                                                '--no-baselines --hands right'),
    (r'--segments 2,4,8,16,32,64,128,256,512', '--segments 2,8 --large-segments 32 --frames 30 '
                                               '--reference-frames 5'),
    (r'bench --train --report', 'bench --train --train-takes 1 --data out/corpus --workers 1 '
                                '--report'),
    (r'--bodies 1 6 12 --burners 0 2 --seconds 15', '--bodies 1 2 --burners 0 2 --seconds 1.5 '
                                                    '--warmup 0.5 --in-process-frames 20 '
                                                    '--paced-frames 10'),
    (r'--duration 10', '--duration 6'),
    (r'replay out/rep01_bag --rate 1.0', 'replay out/rep01_bag --rate 8.0'),
]


def readme_commands():
    """Return the lines of the README's ``sh`` blocks, comments stripped, in order."""
    commands, in_block = [], False
    for line in README.read_text().splitlines():
        if line.startswith('```'):
            in_block = (not in_block) and line.strip() == '```sh'
            continue
        if in_block:
            command = re.sub(r'\s+#.*$', '', line).strip()
            if command:
                commands.append(command)
    return commands


def reduced(command):
    for pattern, replacement in REDUCED:
        command = re.sub(pattern, replacement, command)
    return command


def test_readme_starts_with_the_demo_and_the_tests():
    commands = readme_commands()
    assert commands[:2] == ['make demo', 'make test']


def test_every_reduction_applies_to_a_readme_command():
    commands = readme_commands()
    for pattern, _ in REDUCED:
        assert any(re.search(pattern, command) for command in commands), pattern


@pytest.fixture(scope='module')
def scratch_clone(tmp_path_factory):
    clone = tmp_path_factory.mktemp('readme') / 'finger_synth'
    subprocess.run(['git', 'clone', '--quiet', str(REPO), str(clone)], check=True, timeout=120)
    # The working tree as it is now, so that uncommitted edits are tested too.
    tracked = subprocess.run(['git', 'ls-files', '-co', '--exclude-standard'], cwd=REPO,
                             capture_output=True, text=True, check=True).stdout.split()
    for name in tracked:
        target = clone / name
        target.parent.mkdir(parents=True, exist_ok=True)
        if (REPO / name).is_file():
            shutil.copy2(REPO / name, target)
    (clone / '.venv').symlink_to(REPO / '.venv')
    return clone


@pytest.mark.slow
def test_readme_commands_run_in_order_in_a_scratch_clone(scratch_clone):
    env = dict(os.environ)
    env.pop('PYTHONPATH', None)
    for command in readme_commands():
        run = reduced(command)
        result = subprocess.run(['bash', '-c', '. .venv/bin/activate && ' + run],
                                cwd=scratch_clone, env=env, capture_output=True, text=True,
                                timeout=600)
        assert result.returncode == 0, (
            f'README command failed: {command}\n(ran: {run})\n'
            f'{result.stdout[-3000:]}\n{result.stderr[-3000:]}')
    for output in ('out/corpus/labels.csv', 'out/model.npz', 'out/report.json',
                   'out/bench.json', 'out/rep01_bag', 'out/demo/summary.txt'):
        assert (scratch_clone / output).exists(), output


@pytest.mark.ros
def test_the_topic_table_gives_the_depths_the_nodes_publish_with():
    # The README said keep last 10 for /finger_joint_states, whose writer keeps 100.
    pytest.importorskip('rclpy')  # tf_qos is of the ROS layer (not in make test-oldest)
    from finger_synth.nodes.tf_qos import JOINT_STATE_QOS, TF_QOS, TF_STATIC_QOS
    rows = {match.group(1): match.group(2) for match in re.finditer(
        r'^\| `(/[a-z_]+)`[^|]*\|([^|]*)\|', README.read_text().replace('\\|', '/'), re.M)}
    for topic, qos in [('/tf', TF_QOS), ('/tf_static', TF_STATIC_QOS),
                       ('/finger_joint_states', JOINT_STATE_QOS)]:
        assert re.search(rf'[;,] reliable, [a-z ]+, keep last {qos.depth}\b', rows[topic]), topic
