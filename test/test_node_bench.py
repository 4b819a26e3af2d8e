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

"""The latency benchmark: its statistics, and one short real run over DDS."""

import json
import os
import select
import signal
import subprocess
import sys
import types

import pytest

pytest.importorskip('rclpy')
from finger_synth.nodes.bench_messages import (  # noqa: E402, I100 - after the rclpy skip
    bench_messages, joint_state_stamp, StampedBytes)
from finger_synth.nodes.endpoint_matching import matched_publishers  # noqa: E402
from finger_synth.nodes.latency_probe import percentile_summary  # noqa: E402
from finger_synth.tools.latency_bench import format_table, main, PROG  # noqa: E402
import numpy as np  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402
from ros_test_support import wait_for, write_synthetic_model  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from tf2_msgs.msg import TFMessage  # noqa: E402

SIDES = ('left', 'right')


def test_matched_publishers_counts_the_writers_of_a_subscription(context):
    import rclpy
    node = rclpy.create_node('matched_publishers_test', context=context)
    try:
        subscription = node.create_subscription(JointState, '/matched_test', lambda m: None, 10)
        assert matched_publishers(node, subscription) == 0
        node.create_publisher(JointState, '/matched_test', 10)
        assert wait_for(lambda: matched_publishers(node, subscription) == 1)
        # Humble's Subscription lacks get_publisher_count: the node's count of the topic's.
        humble_like = types.SimpleNamespace(topic_name=subscription.topic_name)
        assert matched_publishers(node, humble_like) == 1
        assert matched_publishers(node, types.SimpleNamespace(topic_name='/nobody')) == 0
    finally:
        node.destroy_node()


def test_percentile_summary_matches_numpy():
    values = np.random.default_rng(3).exponential(5.0, size=1000)
    summary = percentile_summary(values)
    assert summary['median_ms'] == pytest.approx(np.median(values))
    assert summary['p99_ms'] == pytest.approx(np.percentile(values, 99))
    assert summary['max_ms'] == values.max() and summary['count'] == 1000
    assert percentile_summary([])['count'] == 0


@pytest.mark.parametrize('layout', ['frame', 'body'])
def test_stamped_bytes_rewrite_every_stamp_and_nothing_else(layout):
    messages = bench_messages(2, 3, layout)[2]
    for msg in messages:
        original = deserialize_message(serialize_message(msg), TFMessage)
        stamp_ns = 1_765_000_000 * 10**9 + 123_456_789
        stamped = StampedBytes(msg)
        for ns in (stamp_ns, stamp_ns + 33_333_333):  # the same buffer, stamped twice
            read = deserialize_message(stamped.stamped(ns), TFMessage)
            assert len(read.transforms) == len(original.transforms)
            for got, want in zip(read.transforms, original.transforms):
                assert (got.header.stamp.sec, got.header.stamp.nanosec) == divmod(ns, 10**9)
                assert got.child_frame_id == want.child_frame_id
                assert got.header.frame_id == want.header.frame_id
                assert got.transform.translation.x == want.transform.translation.x
                assert got.transform.rotation.w == want.transform.rotation.w


def test_joint_state_stamp_reads_the_header_of_a_serialised_message():
    msg = JointState()
    msg.header.stamp.sec, msg.header.stamp.nanosec = 1_765_000_123, 987_654_321
    msg.header.frame_id = 'spine_base_12'
    msg.name = ['lh_thumb_cmc_flex']
    msg.position = [0.25]
    assert joint_state_stamp(bytes(serialize_message(msg))) == (
        1_765_000_123 * 10**9 + 987_654_321, 'spine_base_12')


@pytest.mark.ros
@pytest.mark.slow
def test_a_short_run_reports_latency_and_rate(tmp_path, capsys):
    write_synthetic_model(tmp_path / 'm.npz')
    assert main(['--model', str(tmp_path / 'm.npz'), '--bodies', '2', '--seconds', '1.5',
                 '--warmup', '0.5', '--in-process-frames', '20', '--paced-frames', '10',
                 '--json', str(tmp_path / 'latency.json')]) == 0
    report = json.loads((tmp_path / 'latency.json').read_text())
    (result,) = report['results']
    assert result['bodies'] == 2 and result['bodies_seen'] == 2
    assert result['answered_fraction'] > 0.9
    assert result['output_rate_hz_per_body'] == pytest.approx(30.0, rel=0.1)
    latency = result['tf_to_joint_state']
    assert 0 < latency['median_ms'] <= latency['p99_ms'] <= latency['max_ms']
    assert 'TF->JointState' in capsys.readouterr().out
    assert result['late_frames'] >= 0 and result['burners'] == 0
    assert 0 < result['node_cpu_ms_per_body_frame'] < 1e3 / 30.0 * 2  # two cores at most
    # Idle, the node spins and keeps DDS alive at a small share of a core.
    assert 0 <= result['node_idle_cpu_ms_per_s'] < 500
    assert 0 <= result['node_cpu_ms_per_body_frame_above_idle'] <= \
        result['node_cpu_ms_per_body_frame']
    # The core without DDS cannot cost more than the node that runs it and its middleware
    # by more than the noise of a short run.
    assert 0 < result['in_process_cpu_ms_per_body_frame'] < \
        2 * result['node_cpu_ms_per_body_frame']
    assert 0 < result['in_process_paced_cpu_ms_per_body_frame'] < 1e3 / 30.0
    assert format_table(report['results']).count('\n') == 1


@pytest.mark.parametrize('options, message', [
    (['--seconds', '0'], '--seconds must be > 0 and --warmup >= 0'),
    (['--seconds', '-1'], '--seconds must be > 0 and --warmup >= 0'),
    (['--warmup', '-0.5'], '--seconds must be > 0 and --warmup >= 0'),
    (['--paced-frames', '5'], '--paced-frames must be 0 or >= 10 (got --paced-frames 5)'),
    (['--bodies', '6', '0'], '--bodies must be >= 1 (got --bodies 6 0)')])
def test_non_positive_seconds_or_negative_warmup_are_refused(options, message, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(['--bodies', '1', *options])  # a later --bodies replaces this one
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert f'{PROG}: error: ' in err and message in err


@pytest.mark.ros
def test_an_unreadable_model_is_an_error_line_not_a_traceback(tmp_path, capsys):
    truncated = tmp_path / 'truncated.npz'
    truncated.write_bytes(write_synthetic_model(tmp_path / 'm.npz').read_bytes()[:300])
    for model in (tmp_path / 'nope.npz', truncated):
        assert main(['--model', str(model), '--bodies', '1', '--seconds', '1']) == 2
        err = capsys.readouterr().err
        assert err.startswith(f'{PROG}: error: ') and str(model) in err
        assert err.count('\n') == 1


@pytest.mark.ros
def test_each_run_says_what_it_times_before_the_in_process_timing(tmp_path):
    model = write_synthetic_model(tmp_path / 'm.npz')
    # 2,000 frames of 6 bodies take seconds (8 here): the line must come before them.
    process = subprocess.Popen(
        [sys.executable, '-m', 'finger_synth.tools.latency_bench', '--model', str(model),
         '--bodies', '6', '--in-process-frames', '2000', '--paced-frames', '150'],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=dict(os.environ))
    try:
        ready, _, _ = select.select([process.stderr], [], [], 30.0)
        line = process.stderr.readline() if ready else ''
        running = process.poll() is None
    finally:
        # SIGINT, not SIGKILL: a bench past its timing stops the node it started.
        process.send_signal(signal.SIGINT)
        try:
            out, _ = process.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            process.kill()
            out, _ = process.communicate()
    assert line == (f'{PROG}: 6 bodies, 0 burners: timing in process (2000 frames, then 150 '
                    'paced at 30 Hz) ...\n')
    assert running and out == ''  # the table, on stdout, comes at the end


def test_a_json_path_that_is_a_folder_is_refused_before_any_run(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(['--bodies', '1', '--json', str(tmp_path)])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err.splitlines()[-1]
    assert err.startswith(f'{PROG}: error: --json') and str(tmp_path) in err
    assert 'burners' not in err  # no run started (its progress line names them)


def test_help_names_the_console_script_setup_py_installs(capsys):
    import ast
    from pathlib import Path

    from finger_synth.tools import graph_runner
    setup = (Path(__file__).resolve().parents[1] / 'setup.py').read_text()
    scripts = dict(entry.replace(' ', '').split('=') for entry in next(
        ast.literal_eval(node.value) for node in ast.walk(ast.parse(setup))
        if isinstance(node, ast.keyword) and node.arg == 'entry_points')['console_scripts'])
    for module, parse in (('finger_synth.tools.latency_bench', main),
                          ('finger_synth.tools.graph_runner', graph_runner.main)):
        (script,) = [name for name, target in scripts.items() if target == module + ':main']
        with pytest.raises(SystemExit) as exit_info:
            parse(['--help'])
        assert exit_info.value.code == 0
        assert capsys.readouterr().out.startswith(f'usage: {script} '), module


def _row(paced):
    return {'bodies': 1, 'burners': 0, 'input_rate_hz': 30.0, 'output_rate_hz_per_body': 30.0,
            'answered_fraction': 1.0, 'late_frames': 0,
            'tf_to_joint_state': {'median_ms': 1.0, 'p99_ms': 2.0, 'max_ms': 3.0},
            'node_processing': {'median_ms': 0.5, 'p99_ms': 0.9},
            'node_cpu_ms_per_body_frame': 1.5, 'node_cpu_ms_per_body_frame_above_idle': 1.0,
            'in_process_cpu_ms_per_body_frame': 0.4,
            'in_process_paced_cpu_ms_per_body_frame': paced, 'load_average_1min': [0.5, 0.7]}


def test_a_paced_timing_not_run_prints_a_dash():
    lines = format_table([_row(None), _row(0.625)]).splitlines()
    # The paced cell is the last but one column.
    assert [line.split()[-2] for line in lines[1:]] == ['-', '0.62']
    assert 'nan' not in lines[1]
