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
finger_synth_graph and joint_state_recorder: parameter files, a whole graph run, a child dying.

The run uses separate processes over DDS: the bridge (simulated source), the synthesis node
with a synthetic-chain model, and the recorder writing JSON lines and a rosbag2.
"""

import io
import os
from pathlib import Path
import signal
import subprocess
import sys
import threading
import time

from finger_synth.bags.reader import read_bag
from finger_synth.motion.finger_angles import joint_names
from finger_synth.synthesis.recording import (JointStateLog, JointStateRecord,
                                              read_joint_state_log, RecordingError)
from finger_synth.tools.graph_runner import (build_parser, check_override, Graph,
                                             graph_children, GraphOptions, main,
                                             model_is_given, params_files_for, run_graph)

import numpy as np
import pytest
from ros_test_support import wait_for, write_synthetic_model

REPO = Path(__file__).resolve().parents[1]
SIDES = ('left', 'right')


@pytest.fixture(scope='module')
def model_file(tmp_path_factory):
    return write_synthetic_model(tmp_path_factory.mktemp('graph_model') / 'synthetic.npz')


def test_params_files_are_picked_by_node_section(tmp_path):
    (tmp_path / 'a.yaml').write_text('finger_synth_node:\n  ros__parameters:\n    hands: left\n')
    (tmp_path / 'b.yaml').write_text('/**:\n  ros__parameters:\n    use_sim_time: true\n')
    (tmp_path / 'c.yaml').write_text('kinect_bridge:\n  ros__parameters:\n    sim_rate: 30.0\n')
    (tmp_path / 'notes.txt').write_text('finger_synth_node:')
    assert [p.name for p in params_files_for('finger_synth_node', tmp_path)] == ['a.yaml',
                                                                                 'b.yaml']
    assert [p.name for p in params_files_for('kinect_bridge', tmp_path)] == ['b.yaml', 'c.yaml']
    (tmp_path / 'd.yaml').write_text('x: [1, 2\n')
    with pytest.raises(ValueError, match='d.yaml: not valid YAML'):
        params_files_for('kinect_bridge', tmp_path)


def test_the_repository_config_configures_the_synthesis_node():
    files = params_files_for('finger_synth_node', REPO / 'config')
    assert REPO / 'config' / 'finger_synth.yaml' in files


def test_command_line_builds_the_children(tmp_path):
    args = build_parser().parse_args(['--model', 'm.npz', '--record', str(tmp_path / 'o.jsonl'),
                                      '--synth-param', 'hands:=right', '--bridge-param',
                                      'sim_bodies:=2', '--config-dir', str(REPO / 'config')])
    children = {c.name: c for c in graph_children(GraphOptions.from_args(args))}
    assert list(children) == ['bridge', 'synthesis', 'recorder']
    synth = children['synthesis'].command()
    assert synth[1:3] == ['-m', 'finger_synth.nodes.finger_synth_node']
    assert ['-p', 'model_path:=m.npz'] == synth[synth.index('model_path:=m.npz') - 1:][:2]
    assert 'hands:=right' in synth and str(REPO / 'config' / 'finger_synth.yaml') in synth
    assert 'sim_bodies:=2' in children['bridge'].command()
    assert 'source:=simulated' in children['bridge'].command()
    with pytest.raises(Exception):
        check_override('hands=right')
    with pytest.raises(ValueError, match="name:=value, got 'hands=right'"):
        GraphOptions(synth_params=['hands=right'])
    typed = graph_children(GraphOptions(model='m.npz', bridge=False, synth_params=['hands:=right'],
                                        config_dir=str(REPO / 'config')))
    assert [c.name for c in typed] == ['synthesis'] and typed[0].command() == synth


def _synthesis(**options):
    (child,) = graph_children(GraphOptions(bridge=False, **options))
    return child


def test_a_model_comes_from_model_an_override_or_a_parameter_file(tmp_path):
    config = str(REPO / 'config')  # its model_path is ''
    assert not model_is_given(_synthesis(config_dir=config))
    assert model_is_given(_synthesis(model='m.npz', config_dir=config))
    assert model_is_given(_synthesis(synth_params=['model_path:=m.npz'], config_dir=config))
    assert not model_is_given(_synthesis(model='m.npz', synth_params=['model_path:='],
                                         config_dir=config))
    (tmp_path / 'all.yaml').write_text('/**:\n  ros__parameters:\n    model_path: m.npz\n')
    assert model_is_given(_synthesis(config_dir=str(tmp_path)))
    (tmp_path / 'z.yaml').write_text('finger_synth_node:\n  ros__parameters:\n'
                                     '    model_path: ""\n')
    assert not model_is_given(_synthesis(config_dir=str(tmp_path)))


def test_no_model_is_refused_before_any_node_starts(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(['--no-bridge', '--duration', '1'])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert 'finger_synth_graph: error: --model is required' in err and '[FATAL]' not in err


@pytest.mark.parametrize('duration', ['nan', 'inf', '0', '-1'])
def test_a_duration_that_never_or_already_ended_is_refused_before_any_node_starts(
        model_file, capsys, duration):
    # nan ran until killed; 0 and -1 started the graph only to stop it, with exit status 0.
    with pytest.raises(SystemExit) as exit_info:
        main(['--model', str(model_file), '--no-bridge', '--duration', duration])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert (f'argument --duration: expected a finite number of seconds > 0, got {duration}\n'
            in err) and '[finger_synth_graph]' not in err


def test_a_model_that_is_no_file_is_refused_before_any_node_starts(model_file, tmp_path):
    missing = tmp_path / 'nope.npz'
    (tmp_path / 'any.yaml').write_text(f'/**:\n  ros__parameters:\n    model_path: {missing}\n')
    for options, named in (
            (['--model', str(missing)], f'--model {missing}: no such file'),
            (['--model', str(tmp_path)], f'--model {tmp_path}: not a file'),
            (['--model', str(model_file), '--synth-param', f'model_path:={missing}'],
             f'--synth-param model_path:={missing}: no such file'),
            (['--config-dir', str(tmp_path)],
             f'model_path {missing} of the parameter files: no such file')):
        result = subprocess.run([sys.executable, '-m', 'finger_synth.tools.graph_runner',
                                 '--duration', '1', *options], env=dict(os.environ),
                                capture_output=True, text=True, timeout=60)
        assert result.returncode == 2, result.stdout + result.stderr
        assert result.stderr.splitlines()[-1] == f'finger_synth_graph: error: {named}'
        assert 'started' not in result.stdout + result.stderr


def test_joint_state_log_round_trip_and_errors(tmp_path):
    rng = np.random.default_rng(0)
    names = joint_names('left')
    records = [JointStateRecord(10**18 + k, 10**18 + k + 5, 'spine_base_1', names,
                                rng.normal(size=20)) for k in range(3)]
    records[1].position[4] = np.nan
    with JointStateLog(tmp_path / 'log' / 'a.jsonl') as log:
        for record in records:
            log.write(record)
    back = read_joint_state_log(tmp_path / 'log' / 'a.jsonl')
    assert [r.stamp_ns for r in back] == [r.stamp_ns for r in records]
    np.testing.assert_array_equal(back[1].position, records[1].position)
    assert back[0].name == names and back[0].velocity.size == 0
    (tmp_path / 'bad.jsonl').write_text((tmp_path / 'log' / 'a.jsonl').read_text()
                                        + '{"stamp_ns": 1, "receive_ns": 2, "name": ["a"], '
                                        '"position": [1, 2]}\n')
    with pytest.raises(RecordingError, match='bad.jsonl:4: 2 positions for 1 names'):
        read_joint_state_log(tmp_path / 'bad.jsonl')
    (tmp_path / 'torn.jsonl').write_text('{"stamp_ns": 1, "rec')
    with pytest.raises(RecordingError, match='torn.jsonl:1'):
        read_joint_state_log(tmp_path / 'torn.jsonl')


@pytest.mark.ros
@pytest.mark.slow
def test_the_graph_runs_records_and_stops_cleanly_on_sigint(model_file, tmp_path):
    record = tmp_path / 'joint_states.jsonl'
    bag = tmp_path / 'bag'
    args = [sys.executable, '-m', 'finger_synth.tools.graph_runner', '--model', str(model_file),
            '--record', str(record), '--recorder-param', f'record_bag:={bag}',
            '--synth-param', 'lost_timeout:=0.5']
    process = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                               env=dict(os.environ), cwd=REPO)
    try:
        wait_for(lambda: process.poll() is not None
                 or (record.exists() and len(record.read_text().splitlines()) >= 60),
                 timeout=40.0, interval=0.2)
        assert process.poll() is None, 'the graph ended by itself'
        process.send_signal(signal.SIGINT)
        output, _ = process.communicate(timeout=30)
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
    text = output.decode()
    assert process.returncode == 0, text
    assert '[synthesis]' in text and '[bridge]' in text and '[recorder]' in text
    records = read_joint_state_log(record)
    assert len(records) >= 60
    assert records[0].name == joint_names('left') + joint_names('right')
    assert all(r.frame_id == 'spine_base_1' for r in records)
    stamps = np.array([r.stamp_ns for r in records[:60]]) * 1e-9
    assert 1 / np.median(np.diff(stamps)) == pytest.approx(30.0, rel=0.05)
    stored = [m for m in read_bag(bag) if m.topic == '/finger_joint_states']
    assert len(stored) == len(records)


@pytest.mark.ros
def test_the_runner_fails_when_a_child_dies(tmp_path):
    stream = io.StringIO()
    options = GraphOptions(model=str(tmp_path / 'missing.npz'), bridge=False,
                           config_dir=str(REPO / 'config'))
    started = time.monotonic()
    assert run_graph(graph_children(options), duration=30.0, stream=stream) == 1
    assert time.monotonic() - started < 25.0
    text = stream.getvalue()
    assert 'synthesis exited early with code 1' in text
    assert 'missing.npz' in text


@pytest.mark.ros
@pytest.mark.slow
def test_a_wrong_typed_parameter_stops_the_graph_without_a_traceback(model_file):
    # The synthesis node refuses max_bodies:=six at start-up; the runner then stops the bridge
    # early, whatever it is doing (importing, building its source, spinning).
    stream = io.StringIO()
    options = GraphOptions(model=str(model_file), synth_params=['max_bodies:=six'],
                           config_dir=str(REPO / 'config'))
    assert run_graph(graph_children(options), duration=60.0, stream=stream) == 1
    text = stream.getvalue()
    assert 'synthesis exited early with code 1' in text, text
    assert "parameter max_bodies: expected int like 6, got 'six'" in text, text
    assert 'Traceback' not in text and 'KeyboardInterrupt' not in text, text


@pytest.mark.ros
@pytest.mark.slow
def test_the_duration_counts_from_the_first_recorded_message(model_file, tmp_path):
    record = tmp_path / 'joint_states.jsonl'
    # Start-up alone (three rclpy imports, the model) takes seconds here: counted from the
    # start of the processes, 2 s would record little or nothing.
    result = subprocess.run(
        [sys.executable, '-m', 'finger_synth.tools.graph_runner', '--model', str(model_file),
         '--record', str(record), '--duration', '2', '--synth-param', 'lost_timeout:=0.5'],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, env=dict(os.environ), cwd=REPO,
        timeout=150)
    assert result.returncode == 0, result.stdout.decode()
    received = np.array([r.receive_ns for r in read_joint_state_log(record)]) * 1e-9
    assert received[-1] - received[0] >= 1.5, result.stdout.decode()


@pytest.mark.ros
def test_a_graph_that_records_nothing_stops_and_fails(model_file, tmp_path, monkeypatch):
    from finger_synth.tools import graph_runner
    monkeypatch.setattr(graph_runner, 'STARTUP_TIMEOUT_S', 3.0)
    stream = io.StringIO()
    record = tmp_path / 'never.jsonl'
    # No bridge: no TF, so the synthesis node publishes nothing to record.
    options = GraphOptions(model=str(model_file), bridge=False, record=str(record),
                           config_dir=str(REPO / 'config'))
    assert run_graph(graph_children(options), duration=1.0, stream=stream,
                     record=str(record)) == 1
    assert f'no JointState recorded in {record} within 3 s' in stream.getvalue()


def _graph_without_children(monkeypatch, startup_timeout_s):
    """Return a Graph of no processes, with this start-up limit, and the time it was made."""
    from finger_synth.tools import graph_runner
    monkeypatch.setattr(graph_runner, 'STARTUP_TIMEOUT_S', startup_timeout_s)
    return Graph([], stream=io.StringIO()), time.monotonic()


def _watch(graph, duration, record, write_after=None, stale=False):
    """Start ``graph.watch`` in a thread; write a line to ``record`` after ``write_after`` s."""
    if stale:
        record.write_text('{"left": "from an earlier run"}\n')
    stop = threading.Event()
    watcher = threading.Thread(target=graph.watch, args=(duration, stop, str(record)))
    watcher.start()
    if write_after is not None:
        time.sleep(write_after)
        record.write_text('{}\n')  # what the recorder does: truncate, then write
    return watcher, stop


@pytest.mark.parametrize('duration', [None, 0.4])
def test_a_recording_graph_runs_its_duration_from_the_first_line_or_until_stopped(
        tmp_path, monkeypatch, duration):
    graph, started = _graph_without_children(monkeypatch, 0.3)
    watcher, stop = _watch(graph, duration, tmp_path / 'states.jsonl', write_after=0.1)
    watcher.join(timeout=1.5)
    if duration is None:
        assert watcher.is_alive()  # no duration: until stopped, however long it records
        stop.set()
        watcher.join(timeout=5.0)
    else:
        assert 0.45 < time.monotonic() - started < 1.5
    assert not watcher.is_alive() and not graph.never_recorded


@pytest.mark.parametrize('write_after', [None, 0.2])
def test_a_file_left_from_an_earlier_run_counts_only_once_written_again(
        tmp_path, monkeypatch, write_after):
    graph, started = _graph_without_children(monkeypatch, 0.6)
    watcher, _ = _watch(graph, 0.3, tmp_path / 'old.jsonl', write_after, stale=True)
    watcher.join(timeout=5.0)
    elapsed = time.monotonic() - started
    assert not watcher.is_alive()
    # Stale: the start-up limit ends it, unrecorded; rewritten at 0.2 s: 0.3 s from then.
    assert graph.never_recorded is (write_after is None)
    assert elapsed > (0.6 if write_after is None else 0.45)


def test_without_a_duration_a_graph_waits_for_its_first_message_until_stopped(
        tmp_path, monkeypatch):
    graph, _ = _graph_without_children(monkeypatch, 0.2)
    watcher, stop = _watch(graph, None, tmp_path / 'none.jsonl')
    watcher.join(timeout=0.8)
    assert watcher.is_alive()  # e.g. --no-bridge, waiting for a replay started later
    stop.set()
    watcher.join(timeout=5.0)
    assert not watcher.is_alive() and not graph.never_recorded


def test_the_recorders_last_output_override_is_the_file_watched():
    options = GraphOptions(model='m.npz', record='a.jsonl',
                           recorder_params=['output:=b.jsonl', 'max_messages:=3'])
    assert options.recorded_file == 'b.jsonl'
    assert GraphOptions(model='m.npz', record='a.jsonl').recorded_file == 'a.jsonl'
    assert GraphOptions(model='m.npz').recorded_file is None
