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
A bounded UDP or TCP receiver thread that hands whole messages to a callback.

UDP: one datagram is one message; datagrams longer than ``max_message`` are dropped. TCP:
newline-delimited messages from at most ``max_clients`` connections; a line longer than
``max_message`` is dropped up to its newline, so one bad sender cannot grow memory. Binds to
127.0.0.1 unless told otherwise. The callbacks run on the receiver thread and must not raise
(exceptions are caught and counted as drops, so the thread never dies on input).
:class:`NetworkSource` is the skeleton source a receiver feeds.
"""

import selectors
import socket
import threading
from typing import Callable

from finger_synth.sources.base import SkeletonSource, SourceError

PROTOCOLS = ('udp', 'tcp')
LOOPBACK = '127.0.0.1'


class NetworkReceiver:
    """
    Receive messages on a socket in a background thread.

    Parameters
    ----------
    protocol
        ``'udp'`` or ``'tcp'``.
    host
        address to bind (``'127.0.0.1'`` by default; ``'0.0.0.0'`` for a remote host).
    port
        port to bind (0 picks a free one; see :attr:`address`).
    on_message
        called with each message's bytes (without the TCP newline).
    on_drop
        called with a reason for each dropped message.
    max_message
        largest accepted message, bytes.
    max_clients
        most simultaneous TCP connections (more are refused).

    Raises
    ------
    SourceError
        unknown protocol, or the address cannot be bound (from :meth:`start`).

    """

    def __init__(self, protocol: str, host: str, port: int,
                 on_message: Callable[[bytes], None], on_drop: Callable[[str], None],
                 max_message: int = 65507, max_clients: int = 4):
        if protocol not in PROTOCOLS:
            raise SourceError(f'protocol must be one of {PROTOCOLS}, got {protocol!r}')
        if not 0 <= int(port) <= 65535:
            raise SourceError(f'port must be in [0, 65535], got {port}')
        self.protocol = protocol
        self.host = host
        self.port = int(port)
        self.on_message = on_message
        self.on_drop = on_drop
        self.max_message = int(max_message)
        self.max_clients = int(max_clients)
        self._socket = None
        self._selector = None
        self._thread = None
        self._stop = threading.Event()
        self._buffers = {}  # TCP connection -> [bytearray, discarding: bool]

    @property
    def address(self) -> tuple[str, int]:
        """Return the bound (host, port)."""
        if self._socket is None:
            raise SourceError('receiver not started')
        return self._socket.getsockname()[:2]

    def start(self) -> None:
        """Bind the socket and start the receiver thread."""
        kind = socket.SOCK_DGRAM if self.protocol == 'udp' else socket.SOCK_STREAM
        sock = socket.socket(socket.AF_INET, kind)
        try:
            if self.protocol == 'tcp':
                # Rebinding after a restart must not wait for TIME_WAIT; for UDP the option
                # would let two receivers share a port silently, so it stays off there.
                sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            sock.bind((self.host, self.port))
            if self.protocol == 'tcp':
                sock.listen(self.max_clients)
        except OSError as error:
            sock.close()
            raise SourceError(f'cannot bind {self.protocol} {self.host}:{self.port}: '
                              f'{error.strerror or error}') from None
        sock.setblocking(False)
        self._socket = sock
        self._selector = selectors.DefaultSelector()
        self._selector.register(sock, selectors.EVENT_READ, 'listen')
        self._thread = threading.Thread(target=self._run, name=f'{self.protocol}-receiver',
                                        daemon=True)
        self._thread.start()

    def close(self) -> None:
        """Stop the thread and close every socket (idempotent)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
            self._thread = None
        if self._selector is not None:
            for key in list(self._selector.get_map().values()):
                key.fileobj.close()
            self._selector.close()
            self._selector = None
        self._socket = None
        self._buffers.clear()

    def _deliver(self, data: bytes) -> None:
        try:
            self.on_message(data)
        except Exception as error:  # noqa: B902 - input must never kill the receiver thread
            self.on_drop(f'{type(error).__name__}: {str(error)[:120]}')

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                events = self._selector.select(timeout=0.1)
            except (OSError, ValueError):
                return
            for key, _ in events:
                if key.data == 'listen' and self.protocol == 'udp':
                    self._read_datagram(key.fileobj)
                elif key.data == 'listen':
                    self._accept(key.fileobj)
                else:
                    self._read_stream(key.fileobj)

    def _read_datagram(self, sock) -> None:
        try:
            data = sock.recv(self.max_message + 1)
        except OSError:
            return
        if len(data) > self.max_message:
            self.on_drop(f'datagram longer than {self.max_message} bytes')
            return
        self._deliver(data)

    def _accept(self, sock) -> None:
        try:
            connection, peer = sock.accept()
        except OSError:
            return
        if len(self._buffers) >= self.max_clients:
            connection.close()
            self.on_drop(f'refused connection from {peer[0]}: {self.max_clients} clients '
                         'already connected')
            return
        connection.setblocking(False)
        self._buffers[connection] = [bytearray(), False]
        self._selector.register(connection, selectors.EVENT_READ, 'client')

    def _drop_connection(self, connection) -> None:
        self._selector.unregister(connection)
        self._buffers.pop(connection, None)
        connection.close()

    def _read_stream(self, connection) -> None:
        try:
            chunk = connection.recv(65536)
        except BlockingIOError:
            return
        except OSError:
            chunk = b''
        if not chunk:
            self._drop_connection(connection)
            return
        state = self._buffers[connection]
        buffer = state[0]
        buffer.extend(chunk)
        while True:
            end = buffer.find(b'\n')
            if end < 0:
                break
            line = bytes(buffer[:end])
            del buffer[:end + 1]
            if state[1]:
                state[1] = False  # the end of an over-long line: resume with the next
                continue
            line = line.rstrip(b'\r')
            if len(line) > self.max_message:
                self.on_drop(f'line longer than {self.max_message} bytes')
            elif line.strip():
                self._deliver(line)
        if len(buffer) > self.max_message:
            buffer.clear()
            if not state[1]:
                state[1] = True
                self.on_drop(f'line longer than {self.max_message} bytes')


class NetworkSource(SkeletonSource):
    """
    A skeleton source fed by a :class:`NetworkReceiver`.

    Subclasses create ``self.receiver`` in ``__init__`` with their message handler as
    ``on_message`` and ``self.throttle.drop`` as ``on_drop``; the handler queues frames with
    :meth:`SkeletonSource._push`.
    """

    receiver: NetworkReceiver

    @property
    def address(self) -> tuple[str, int]:
        """Return the bound (host, port)."""
        return self.receiver.address

    def start(self) -> None:
        """Bind and start receiving (SourceError when the port is taken)."""
        self.receiver.start()

    def close(self) -> None:
        """Stop receiving."""
        self.receiver.close()
