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
The latency benchmark's probe: the ROS side of ``finger_synth.tools.latency_bench``.

It publishes the bench's ``/tf`` (:mod:`finger_synth.nodes.bench_messages`: waving bodies,
pre-serialised and stamped in place) at RATE, and times the ``/finger_joint_states`` that
come back from their headers' bytes, on the events executor between two sends, in one thread
(:class:`Probe`). The bench itself (node process, burners, in-process timing, the table) holds
no ROS code.
"""

import contextlib
import os
from pathlib import Path
import time

from diagnostic_msgs.msg import DiagnosticArray
from finger_synth.nodes.bench_messages import bench_messages, joint_state_stamp, StampedBytes
from finger_synth.nodes.runtime import fastest_executor
import numpy as np
import rclpy
from sensor_msgs.msg import JointState
from tf2_msgs.msg import TFMessage

RATE = 30.0  # the sensor rate the probe sends at, Hz


def percentile_summary(values) -> dict:
    """Return median, p99, max and count of ``values`` (ms), NaN when empty."""
    values = np.asarray(values, dtype=float)
    if values.size == 0:
        return {'median_ms': float('nan'), 'p99_ms': float('nan'), 'max_ms': float('nan'),
                'count': 0}
    return {'median_ms': float(np.median(values)), 'p99_ms': float(np.percentile(values, 99)),
            'max_ms': float(values.max()), 'count': int(values.size)}


def cpu_seconds(pid: int) -> float:
    """User + system CPU time (s) of process ``pid`` so far, all threads (Linux /proc)."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    # utime and stime are fields 14 and 15 of proc(5); the split starts at field 3.
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


@contextlib.contextmanager
def probe_context():
    """Yield an initialised rclpy context of its own for the probe; shut it down after."""
    context = rclpy.context.Context()
    rclpy.init(context=context)
    try:
        yield context
    finally:
        rclpy.shutdown(context=context)


class Probe:
    """Publish TF for ``n_bodies`` at RATE and time the JointStates that come back."""

    def __init__(self, context, n_bodies: int, seconds: float, layout: str = 'frame'):
        self.node = rclpy.create_node('finger_synth_latency_probe', context=context)
        self.n_bodies = n_bodies
        self.seconds = seconds
        self.tf = self.node.create_publisher(TFMessage, '/tf', 100)
        self.latencies = []
        self.processing = []
        self.received = {}
        self.measuring = False
        self.measure_from_ns = 0
        self.last_sent_ns = 0
        # Raw: the answers' header is all the probe reads, and a Python message per answer
        # would queue the later bodies' answers behind the earlier ones' conversion.
        self.node.create_subscription(JointState, '/finger_joint_states', self._on_state, 100,
                                      raw=True)
        self.node.create_subscription(DiagnosticArray, '/finger_synth/status',
                                      self._on_status, 100)
        # The node's own executor: the probe's answers are timed as they arrive, not after a
        # Python wait set is rebuilt for each.
        self.executor = fastest_executor(context)
        self.executor.add_node(self.node)
        n_frames = int(RATE * (seconds + 4.0))
        # Built before the run, so that this process spends the run publishing and timing.
        self.messages = [[StampedBytes(m) for m in messages]
                         for messages in bench_messages(n_bodies, n_frames, layout)]

    def _on_state(self, data: bytes):
        now = time.time_ns()
        stamp, frame_id = joint_state_stamp(data)
        if not self.measuring or not self.measure_from_ns <= stamp <= self.last_sent_ns:
            return  # an answer to a warm-up frame, or a lost-body fallback frame at the end
        self.latencies.append((now - stamp) * 1e-6)
        self.received.setdefault(frame_id, []).append(stamp)

    def _on_status(self, msg):
        if self.measuring:
            for status in msg.status:
                for kv in status.values:
                    if kv.key == 'latency_ms':
                        self.processing.append(float(kv.value))

    def close(self):
        """Stop serving and destroy the probe's node."""
        self.executor.shutdown()
        self.node.destroy_node()

    def spin_for(self, seconds: float) -> None:
        """Serve the probe's subscriptions for ``seconds`` (the time until the next send)."""
        deadline = time.perf_counter() + seconds
        while (left := deadline - time.perf_counter()) > 0:
            self.executor.spin_once(timeout_sec=left)

    def run(self, node_pid: int, warmup: float = 2.0, idle: float = 2.0) -> dict:
        """
        Idle, then publish for warm-up + seconds; return the figures of the measured part.

        One thread sends and receives: between two sends it serves the answers, so no second
        Python thread competes for the GIL with the timing.
        """
        # The node's own CPU with no input (DDS housekeeping, its timer), so that the CPU per
        # body-frame can also be given on top of it.
        idle_start, idle_cpu = time.perf_counter(), cpu_seconds(node_pid)
        self.spin_for(idle)
        idle_rate = (cpu_seconds(node_pid) - idle_cpu) / (time.perf_counter() - idle_start)
        period = 1.0 / RATE
        start = time.perf_counter()
        n_warm = int(warmup * RATE)
        n_total = n_warm + int(self.seconds * RATE)
        for i in range(n_total):
            if i == n_warm:
                self.measure_from_ns = time.time_ns()
                self.measuring = True
                measure_start = time.perf_counter()
                cpu_start = cpu_seconds(node_pid)
                load_start = os.getloadavg()[0]
            delay = start + i * period - time.perf_counter()
            if delay > 0:
                self.spin_for(delay)
            stamp = time.time_ns()
            for msg in self.messages[i]:
                self.tf.publish(msg.stamped(stamp))
            self.last_sent_ns = stamp
        elapsed = time.perf_counter() - measure_start
        sent = n_total - n_warm
        self.spin_for(0.5)  # the last answers
        self.measuring = False
        cpu = cpu_seconds(node_pid) - cpu_start
        # Output rate on the stamps the node echoes: answered frames per second of input.
        rates = [(len(s) - 1) / ((max(s) - min(s)) * 1e-9) for s in self.received.values()
                 if len(s) > 1 and max(s) > min(s)]
        answered = [len(s) / sent for s in self.received.values()]
        result = {'bodies': self.n_bodies, 'seconds': round(elapsed, 3),
                  'input_rate_hz': round((sent - 1) / elapsed, 3),
                  'output_rate_hz_per_body': float(np.mean(rates)) if rates else 0.0,
                  'answered_fraction': float(np.mean(answered)) if answered else 0.0,
                  'bodies_seen': len(self.received),
                  'late_frames': int(np.count_nonzero(np.asarray(self.latencies) > 1e3 / RATE)),
                  'load_average_1min': [round(load_start, 2), round(os.getloadavg()[0], 2)]}
        body_frames = sum(len(s) for s in self.received.values())
        result['node_cpu_ms_per_body_frame'] = cpu * 1e3 / body_frames if body_frames else 0.0
        result['node_idle_cpu_ms_per_s'] = idle_rate * 1e3
        result['node_cpu_ms_per_body_frame_above_idle'] = (
            max(cpu - idle_rate * elapsed, 0.0) * 1e3 / body_frames if body_frames else 0.0)
        result['tf_to_joint_state'] = percentile_summary(self.latencies)
        result['node_processing'] = percentile_summary(self.processing)
        return result
