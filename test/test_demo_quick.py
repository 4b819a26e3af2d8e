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
The reduced demo end to end: corpus, training, the ROS graph over DDS, bag, figures, summary.

One run (module fixture, about a minute on a loaded 2-core machine) is checked from every
side: exit code, summary numbers, the bags read back, the images decoded.
"""

import json
import os
import subprocess
import sys

from finger_synth.bags.reader import bag_info, read_bag
from finger_synth.bags.take import GROUND_TRUTH_TOPIC
import numpy as np
from PIL import Image
import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]


@pytest.fixture(scope='module')
def demo(tmp_path_factory):
    out = tmp_path_factory.mktemp('demo') / 'out'
    frame = out.parent / 'readme.png'
    result = subprocess.run(
        [sys.executable, '-m', 'finger_synth', 'demo', '--quick', '--out', str(out),
         '--readme-frame', str(frame)],
        env=dict(os.environ), capture_output=True, text=True, timeout=600)
    return out, frame, result


def test_demo_exits_zero_and_prints_the_summary(demo):
    out, _, result = demo
    assert result.returncode == 0, result.stderr[-3000:]
    for word in ('frames', 'rate', 'estimation', 'finger error', 'latency'):
        assert word in result.stdout
    for stage in ('corpus', 'train', 'input', 'graph', 'analyse', 'bag', 'figures'):
        assert f'{stage} done in' in result.stderr
    assert (out / 'summary.txt').read_text().strip() == result.stdout.strip()


def test_summary_numbers_hold_up(demo):
    out, _, result = demo
    assert result.returncode == 0, result.stderr[-3000:]
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['frames'] == 361  # 12 s of the held-out take at 30 Hz
    # Dropped sensor frames have no output; nearly every other frame must have one.
    assert summary['outputs'] >= 0.9 * summary['frames']
    assert summary['rate_hz'] == pytest.approx(30.0, rel=0.1)
    assert summary['finger_error_rms_deg'] < summary['mean_pose_baseline_rms_deg']
    assert 0.0 <= summary['estimation_rate'] <= 1.0 and summary['gestures']
    assert 0.0 < summary['latency_median_ms'] <= summary['latency_p99_ms']
    # The node is the core over DDS: on frames where both hands track, most outputs are equal
    # (a stall on a loaded machine can make the node reset where the core did not).
    assert summary['identical_to_core_tracking_share'] > 0.5


def test_demo_bag_holds_input_truth_and_output_on_one_time_base(demo):
    out, _, result = demo
    assert result.returncode == 0, result.stderr[-3000:]
    summary = json.loads((out / 'summary.json').read_text())
    info = bag_info(out / 'demo_bag')
    assert info.version == 8
    assert info.topics[GROUND_TRUTH_TOPIC].count == summary['frames']
    assert info.topics['/finger_joint_states'].count == summary['outputs']
    assert info.topics['/tf'].count >= summary['outputs']
    assert info.topics['/tf_static'].qos[0].durability.name == 'TRANSIENT_LOCAL'
    truth = {m.log_time_ns for m in read_bag(out / 'demo_bag', [GROUND_TRUTH_TOPIC])}
    synthesized = {m.log_time_ns for m in read_bag(out / 'demo_bag', ['/finger_joint_states'])}
    assert synthesized <= truth
    # The synthesis node's own recording (record_bag) holds what it published live.
    live = bag_info(out / 'synthesis_bag')
    assert live.topics['/finger_joint_states'].count >= summary['outputs']


def test_figures_are_real_images(demo):
    out, frame, result = demo
    assert result.returncode == 0, result.stderr[-3000:]
    with Image.open(out / 'animation.gif') as gif:
        assert gif.n_frames >= 50
        gif.seek(gif.n_frames // 2)
        middle = np.asarray(gif.convert('RGB'))
    assert middle.std() > 10  # drawn, not blank
    for name in ('demo_frame.png', 'finger_angles.png', 'latency.png'):
        with Image.open(out / name) as image:
            assert image.width >= 400 and image.height >= 300
    with Image.open(frame) as small:
        assert small.width < Image.open(out / 'demo_frame.png').width
    assert frame.stat().st_size < 150_000


def test_a_failing_stage_is_named_and_exits_non_zero(tmp_path):
    # DDS refuses a domain above 232, so the graph's processes die at start-up. (An unknown
    # --hold-out, which used to fail the train stage, is now refused before any stage.)
    result = subprocess.run(
        [sys.executable, '-m', 'finger_synth', 'demo', '--quick', '--out', str(tmp_path)],
        env=dict(os.environ, ROS_DOMAIN_ID='300'), capture_output=True, text=True,
        timeout=300)
    assert result.returncode == 1
    assert 'demo: stage "graph" failed: ' in result.stderr and 'exited with code' in \
        result.stderr
    assert 'Traceback' not in result.stderr
