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

"""The json_stream source over real loopback sockets: UDP datagrams and newline-delimited TCP."""

import json
import socket
import time

from finger_synth.sensor.kinect import JOINT_INDEX, TrackingState
from finger_synth.sources.base import SourceError
from finger_synth.sources.body_json import MAX_MESSAGE_BYTES
from finger_synth.sources.json_stream import JsonStreamSource

import numpy as np
import pytest
from source_test_support import poll_frames


def message(t, body_id=1, x=0.0):
    joints = {'SpineBase': {'p': [x, -0.3, 2.0], 's': 'Tracked'},
              'SpineMid': {'p': [x, 0.0, 2.0], 's': 'Tracked'},
              'WristRight': {'p': [x - 0.4, 0.0, 1.8], 'q': [0, 0, 0, 1], 's': 'Inferred'}}
    return json.dumps({'t': t, 'bodies': [{'id': body_id, 'joints': joints}]})


def test_udp_datagrams_become_frames_and_garbage_is_dropped_and_counted():
    warnings = []
    with JsonStreamSource('udp', port=0, warn=warnings.append, throttle_period=60.0) as source:
        host, port = source.address
        assert host == '127.0.0.1'
        sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            sender.sendto(b'\xff\xfe not json', (host, port))
            sender.sendto(message(1.0).encode(), (host, port))
            sender.sendto(b'{"bodies": [{"id": 1, "joints": {"Nose": {}}}]}', (host, port))
            sender.sendto(message(1.1, body_id=2, x=0.5).encode(), (host, port))
            frames = poll_frames(source, 2)
        finally:
            sender.close()
    assert [(f.time, f.body_id) for f in frames] == [(1.0, 1), (1.1, 2)]
    wrist = JOINT_INDEX['WristRight']
    assert frames[0].tracking[wrist] == TrackingState.INFERRED
    np.testing.assert_allclose(frames[1].positions[JOINT_INDEX['SpineBase']], [0.5, -0.3, 2.0])
    # The spine base lacked an orientation: derived from the positions (y toward SpineMid).
    spine = frames[0].orientations[JOINT_INDEX['SpineBase']]
    assert np.isfinite(spine).all()
    assert source.throttle.dropped == 2
    assert len(warnings) == 1 and 'not a JSON object' in warnings[0]


def test_tcp_lines_split_across_packets_and_over_long_lines_are_skipped():
    with JsonStreamSource('tcp', port=0, throttle_period=60.0) as source:
        client = socket.create_connection(source.address)
        try:
            first = message(2.0).encode() + b'\r\n'
            client.sendall(first[:10])
            time.sleep(0.05)
            client.sendall(first[10:])
            client.sendall(b'x' * (MAX_MESSAGE_BYTES + 10) + b'\n')
            client.sendall(b'x' * (3 * MAX_MESSAGE_BYTES))  # no newline yet: bounded buffer
            client.sendall(b'\n' + message(2.1).encode() + b'\n\n')
            frames = poll_frames(source, 2)
        finally:
            client.close()
    assert [f.time for f in frames] == [2.0, 2.1]
    assert source.throttle.dropped == 2


def test_tcp_refuses_a_client_beyond_the_limit_while_every_client_is_active():
    warnings = []
    with JsonStreamSource('tcp', port=0, max_clients=1, warn=warnings.append,
                          throttle_period=60.0) as source:
        first = socket.create_connection(source.address)
        time.sleep(0.1)
        second = socket.create_connection(source.address)
        try:
            second.settimeout(2.0)
            assert second.recv(10) == b''  # closed by the source
            first.sendall(message(3.0).encode() + b'\n')
            assert [f.time for f in poll_frames(source, 1)] == [3.0]
        finally:
            first.close()
            second.close()
    assert source.throttle.dropped == 0
    assert any('refused connection' in w and 'all active' in w for w in warnings), warnings


def connections(address, count):
    out = [socket.create_connection(address) for _ in range(count)]
    for sock in out:
        sock.settimeout(3.0)
    return out


def closed_by_server(sock):
    """Whether the server closed ``sock``: end of stream, or a reset (it left bytes unread)."""
    try:
        return sock.recv(10) == b''
    except ConnectionResetError:
        return True


def test_four_idle_connections_do_not_lock_out_a_sender():
    # Every slot held by a silent client: a new sender evicts the longest-idle one (logged).
    warnings = []
    with JsonStreamSource('tcp', port=0, warn=warnings.append, throttle_period=0.0) as source:
        idle = connections(source.address, 4)
        time.sleep(1.2)  # longer than EVICT_IDLE_S
        sender = socket.create_connection(source.address)
        try:
            sender.sendall(message(4.0).encode() + b'\n')
            assert [f.time for f in poll_frames(source, 1)] == [4.0]
            assert idle[0].recv(10) == b''  # the oldest idle client was the one evicted
        finally:
            for sock in idle + [sender]:
                sock.close()
    assert any('evicted connection' in w and 'idle' in w for w in warnings), warnings


def test_slow_partial_lines_and_silent_clients_are_disconnected():
    warnings = []
    with JsonStreamSource('tcp', port=0, max_clients=8, warn=warnings.append,
                          throttle_period=0.0, idle_timeout=1.0,
                          partial_timeout=0.4) as source:
        slow = connections(source.address, 6)  # slowloris: a line that never ends
        silent = connections(source.address, 2)
        try:
            for _ in range(3):
                for sock in slow:
                    sock.sendall(b'{')
                time.sleep(0.2)
            for sock in slow:
                assert closed_by_server(sock)  # closed: partial line too old
            time.sleep(0.7)
            for sock in silent:
                assert closed_by_server(sock)  # closed: silent for idle_timeout
            sender = socket.create_connection(source.address)
            sender.sendall(message(5.0).encode() + b'\n')
            assert [f.time for f in poll_frames(source, 1)] == [5.0]
            sender.close()
        finally:
            for sock in slow + silent:
                sock.close()
    assert sum('partial line waited' in w for w in warnings) == 6, warnings
    assert sum('silent for' in w for w in warnings) == 2, warnings


def test_a_taken_port_and_bad_options_fail_at_start_with_a_clear_error():
    with JsonStreamSource('udp', port=0) as source:
        port = source.address[1]
        with pytest.raises(SourceError, match=f'cannot bind udp 127.0.0.1:{port}'):
            JsonStreamSource('udp', port=port).start()
    with pytest.raises(SourceError, match='protocol'):
        JsonStreamSource('sctp')
    with pytest.raises(SourceError, match='port'):
        JsonStreamSource('udp', port=70000)
    with pytest.raises(SourceError, match='timeouts'):
        JsonStreamSource('tcp', port=0, idle_timeout=0.0)
