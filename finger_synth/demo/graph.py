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
Run the held-out take through the ROS graph: bridge, synthesis node, recorder over DDS.

The three nodes run as separate processes through ``finger_synth_graph``'s runner
(:mod:`finger_synth.tools.graph_runner`, which imports no rclpy itself), with the parameter
files the launch files use: the bridge plays the held-out stream once with its ``file``
source, the synthesis node loads the model (and records its output to a bag with its
``record_bag`` parameter), the recorder logs every JointState with its arrival time. The run
ends once the recorder has seen the whole take, or fails with a message when a process dies
or nothing arrives.
"""

import io
from pathlib import Path
import sys
import threading
import time

from finger_synth.synthesis.recording import read_joint_state_log
from finger_synth.tools.graph_runner import (CLEAN_EXITS, Graph, graph_children, GraphOptions,
                                             STARTUP_TIMEOUT_S)


class GraphError(RuntimeError):
    """The graph did not deliver the take; ``str()`` says which process and why."""


class _LogTail(io.TextIOBase):
    """Keep the last lines of the children's output (shown when something fails)."""

    def __init__(self, echo=None, keep=40):
        self.lines = []
        self.keep = keep
        self.echo = echo
        self._lock = threading.Lock()

    def write(self, text):
        with self._lock:
            for line in text.splitlines():
                if line.strip():
                    self.lines = (self.lines + [line])[-self.keep:]
            if self.echo is not None:
                self.echo.write(text)
        return len(text)


def _record_count(path):
    # Lines written so far, without parsing them (this runs every quarter second).
    try:
        with open(path, 'rb') as stream:
            return stream.read().count(b'\n')
    except OSError:
        return 0


def run_graph(model_path, stream_path, duration_s, out_dir, progress=True, verbose=False):
    """
    Play the stream file through bridge, synthesis node and recorder.

    Parameters
    ----------
    model_path
        the trained model file.
    stream_path
        the skeleton stream (``.jsonl``) the bridge plays once.
    duration_s
        seconds from the stream's first to its last frame.
    out_dir
        folder for ``joint_states.jsonl`` (recorder) and ``synthesis_bag/`` (the node's own
        recording).
    progress
        report on stderr.
    verbose
        forward every log line of the three processes to stderr.

    Returns
    -------
    (records: list of JointStateRecord, wall seconds the graph ran)

    Raises
    ------
    GraphError
        a process died, or no output arrived.

    """
    out_dir = Path(out_dir)
    log_path = out_dir / 'joint_states.jsonl'
    bag_path = out_dir / 'synthesis_bag'
    options = GraphOptions(model=str(model_path), source='file', record=str(log_path),
                           record_bag=str(bag_path),
                           bridge_params=[f'file_path:={stream_path}', 'loop:=false'])
    tail = _LogTail(sys.stderr if verbose else None)
    graph = Graph(graph_children(options), stream=tail)
    started = time.monotonic()
    first_output = None
    last_report = 0.0
    try:
        graph.start()
        while True:
            time.sleep(0.25)
            for name, process in graph.processes.items():
                code = process.poll()
                if code is not None:
                    raise GraphError(f'{name} exited with code {code} during the run:\n    '
                                     + '\n    '.join(tail.lines[-15:]))
            now = time.monotonic()
            count = _record_count(log_path)
            if count and first_output is None:
                first_output = now
            if first_output is None and now - started > STARTUP_TIMEOUT_S:
                raise GraphError(f'no JointState reached the recorder within '
                                 f'{STARTUP_TIMEOUT_S:.0f} s:\n    '
                                 + '\n    '.join(tail.lines[-15:]))
            if progress and now - last_report >= 5.0:
                last_report = now
                print(f'[demo] graph: {count} JointStates recorded after '
                      f'{now - started:.0f} s', file=sys.stderr, flush=True)
            # The whole take has played once the first output is older than the stream.
            if first_output is not None and now - first_output >= duration_s + 1.0:
                break
    finally:
        codes = graph.stop()
    wall = time.monotonic() - started
    bad = [f'{name} (exit {code})' for name, code in codes.items() if code not in CLEAN_EXITS]
    if bad:
        raise GraphError('processes ended badly: ' + ', '.join(bad))
    return read_joint_state_log(log_path), wall
