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
``--help`` of every node prints its usage and parameter table and exits 0 without starting.

Command lines rcl cannot parse end every node with one FATAL line and exit code 1.

Real processes, run in an empty folder: a node that started instead (the recorder writes
joint_states.jsonl there, the synthesis node logs a model_path FATAL) fails the test, and the
timeout catches one that would run forever.
"""

import os
from pathlib import Path
import subprocess
import sys

from finger_synth.nodes import finger_synth_node, joint_state_recorder, kinect_bridge
from finger_synth.nodes.command_line import help_requested, parameter_table
from finger_synth.nodes.replay import PARAMETERS as REPLAY_PARAMETERS
import pytest

REPO = Path(__file__).resolve().parents[1]
NODES = {'finger_synth_node': finger_synth_node.PARAMETERS,
         'kinect_bridge': kinect_bridge.PARAMETERS,
         'joint_state_recorder': joint_state_recorder.PARAMETERS}


@pytest.mark.parametrize('module', sorted(NODES))
def test_help_prints_the_parameters_and_starts_nothing(module, tmp_path):
    result = subprocess.run(
        [sys.executable, '-m', f'finger_synth.nodes.{module}', '--help'], cwd=tmp_path,
        env=dict(os.environ, PYTHONPATH=str(REPO)), capture_output=True, text=True, timeout=30)
    assert result.returncode == 0, result.stderr
    assert result.stderr == '' and list(tmp_path.iterdir()) == []
    lines = result.stdout.splitlines()
    assert lines[0] == module
    assert (f'usage: python -m finger_synth.nodes.{module} --ros-args -p name:=value ...'
            in lines)
    for name, (default, description) in NODES[module].items():
        row = next(line for line in lines if line.split()[:1] == [name])
        assert row.endswith(description) and repr(default) in row


def test_a_string_array_placeholder_is_shown_as_the_empty_list_it_stands_for():
    rows = {line.split()[0]: line for line in parameter_table(REPLAY_PARAMETERS).splitlines()}
    assert rows['topics'].split()[1] == '[]'
    assert rows['bag'].split()[1] == "''" and rows['rate'].split()[1] == '1.0'


def test_help_counts_only_before_ros_args():
    assert help_requested(['node', '-h'])
    assert help_requested(['node', '--help', '--ros-args', '-p', 'a:=1'])
    assert not help_requested(['node', '--ros-args', '-p', 'a:=1', '--help'])
    assert not help_requested(['node', '--ros-args', '-p', 'output:=-h'])
    assert not help_requested(['node'])


@pytest.mark.parametrize('module', sorted(NODES) + ['replay'])
@pytest.mark.parametrize('ros_args, complaint', [
    (['-p', 'model_path=x.npz'], "Couldn't parse parameter override rule: '-p model_path=x.npz'"),
    (['-p'], "Couldn't parse trailing -p flag"),
    (['--params-file', 'no_such.yaml'], "Couldn't parse params file"),
    (['--bogus', '-p', 'a:=1'], 'unknown ROS argument(s) --bogus'),
])
def test_an_unparsable_command_line_is_one_fatal_line_not_a_traceback(
        module, ros_args, complaint, tmp_path):
    before = ['bag'] if module == 'replay' else []
    result = subprocess.run(
        [sys.executable, '-m', f'finger_synth.nodes.{module}', *before, '--ros-args',
         *ros_args], cwd=tmp_path, env=dict(os.environ, PYTHONPATH=str(REPO)),
        capture_output=True, text=True, timeout=60)
    assert result.returncode == 1, result.stderr
    assert 'Traceback' not in result.stderr
    fatal = [line for line in result.stderr.splitlines() if line.startswith('[FATAL]')]
    assert len(fatal) == 1, result.stderr
    assert 'bad --ros-args' in fatal[0] and complaint in fatal[0], result.stderr
    assert ' at /' not in fatal[0]  # rcl's C source locations are left out
