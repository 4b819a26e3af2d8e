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
kinect_bridge as a process under hostile input: many body ids, python-osc's log floods.

Real processes and loopback sockets. The per-body state of the bridge (cached messages) is
bounded however many distinct ids arrive; python-osc's root-logger warnings go through the
bridge's throttle instead of one stderr line each.
"""

import json
from pathlib import Path
import signal
import socket
import struct
import time

from finger_synth.sensor.kinect import JOINTS
import pytest
from ros_test_support import start_logged_node, wait_for

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def free_port(kind):
    with socket.socket(socket.AF_INET, kind) as sock:
        sock.bind(('127.0.0.1', 0))
        return sock.getsockname()[1]


def body_message(t, body_id):
    # Every joint tracked, so that each body costs the bridge its full set of 25 transforms.
    joints = {name: {'p': [0.01 * k, 0.02 * k - 0.3, 2.0], 's': 'Tracked'}
              for k, name in enumerate(JOINTS)}
    return json.dumps({'t': t, 'bodies': [{'id': body_id, 'joints': joints}]}) + '\n'


def rss_kb(pid) -> int:
    for line in Path(f'/proc/{pid}/status').read_text().splitlines():
        if line.startswith('VmRSS:'):
            return int(line.split()[1])
    raise AssertionError('no VmRSS')


def stop(process) -> str:
    process.send_signal(signal.SIGTERM)
    process.wait(timeout=20.0)
    process.log.close()
    return Path(process.log.name).read_text()


def start_bridge(tmp_path, name, params):
    log = tmp_path / f'{name}.log'
    process = start_logged_node('finger_synth.nodes.kinect_bridge', log, params)
    assert wait_for(lambda: (log.exists() and 'publishing /tf' in log.read_text())
                    or process.poll() is not None, timeout=60.0), log.read_text()
    assert process.poll() is None, log.read_text()
    return process


def test_thousands_of_body_ids_keep_the_bridge_memory_bounded(tmp_path):
    port = free_port(socket.SOCK_STREAM)
    process = start_bridge(tmp_path, 'ids', {'source': 'json_stream', 'protocol': 'tcp',
                                             'port': port, 'time_mode': 'receipt'})
    try:
        sender = socket.create_connection(('127.0.0.1', port))

        def send(ids):
            for k, body_id in enumerate(ids):
                sender.sendall(body_message(float(body_id), body_id).encode())
                if k % 50 == 49:
                    time.sleep(0.1)  # 500 ids a second: the bridge's queue never overflows

        send(range(1, 301))  # warm-up: allocator, DDS buffers, the first cache generation
        time.sleep(0.5)
        before = rss_kb(process.pid)
        send(range(1000, 5000))
        time.sleep(1.0)
        grown_mb = (rss_kb(process.pid) - before) / 1024
        sender.close()
    finally:
        output = stop(process)
    assert process.returncode == 0, output
    # Unbounded (before the registry) these 4000 ids cost 39.6 MB; bounded, the 64 held
    # bodies do not grow with the ids (0.8 MB seen).
    print(f'bridge RSS grew {grown_mb:.1f} MB for 4000 body ids')
    assert grown_mb < 6.0, f'bridge RSS grew {grown_mb:.1f} MB for 4000 body ids'


def empty_content_bundle(size=60000):
    # '#bundle', a time tag, then zero-length elements: python-osc warns once per element.
    return b'#bundle\x00' + struct.pack('>Q', 1) + b'\x00\x00\x00\x00' * ((size - 16) // 4)


def test_python_osc_warnings_are_throttled_like_the_bridges_own(tmp_path):
    port = free_port(socket.SOCK_DGRAM)
    process = start_bridge(tmp_path, 'osc', {'source': 'osc', 'port': port,
                                             'warn_period': 60.0})
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
            for _ in range(5):
                sock.sendto(empty_content_bundle(), ('127.0.0.1', port))
        time.sleep(2.0)
    finally:
        output = stop(process)
    assert process.returncode == 0, output
    flood = [line for line in output.splitlines() if 'Could not identify content type' in line]
    assert len(flood) <= 1, f'{len(flood)} python-osc lines, e.g. {flood[:2]}'
    assert len(flood) == 1 and 'python-osc' in flood[0], output[-2000:]


def test_the_end_of_a_burst_of_bad_packets_is_logged_once_its_period_is_over(tmp_path):
    port = free_port(socket.SOCK_DGRAM)
    process = start_bridge(tmp_path, 'burst', {'source': 'json_stream', 'protocol': 'udp',
                                               'port': port, 'warn_period': 1.0})
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
            for k in range(5):
                sock.sendto(f'not json {k}\n'.encode(), ('127.0.0.1', port))
        # Nothing more arrives: only the bridge's own timer can say what the burst held back.
        assert wait_for(lambda: 'dropped 4 inputs' in Path(process.log.name).read_text(),
                        timeout=10.0)
    finally:
        output = stop(process)
    assert process.returncode == 0, output
    drops = [line for line in output.splitlines() if 'dropped' in line]
    assert len(drops) == 2, output[-2000:]
    assert 'dropped an input:' in drops[0]
    assert 'dropped 4 inputs since the last report; latest: not a JSON object' in drops[1], drops
