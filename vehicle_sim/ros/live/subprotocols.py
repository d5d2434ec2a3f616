"""One WebSocket port for both names of the Foxglove WebSocket protocol, v1.

The protocol (github foxglove/ws-protocol, docs/spec.md) is negotiated by the WebSocket
subprotocol: ROS's foxglove_bridge, Foxglove's own client library (@foxglove/ws-protocol,
FoxgloveClient.SUPPORTED_SUBPROTOCOL) and the tools built on it (Lichtblick, the Foxglove app's
ROS connection) ask for `foxglove.websocket.v1`; foxglove-sdk serves the same messages under the
name `foxglove.sdk.v1` and answers any other request with HTTP 400. SubprotocolFront listens on
the public port and hands each connection to the foxglove-sdk server on a private loopback port:
in the client's opening handshake (RFC 6455 section 4) it names the requested
`foxglove.websocket.v1` `foxglove.sdk.v1`, and in the server's 101 answer names it back, so each
client sees the protocol it asked for. The accept key depends on Sec-WebSocket-Key only, so
nothing else changes; after the handshake the bytes pass unchanged both ways (frames,
compression, close). A client that asks for `foxglove.sdk.v1` (or for neither) is passed through
as it is.

No ROS import: plain sockets, one daemon thread per connection and one that accepts.
"""
from __future__ import annotations

import select
import socket
import threading

SDK = 'foxglove.sdk.v1'
WEBSOCKET_V1 = 'foxglove.websocket.v1'
_HEADER = 'sec-websocket-protocol'
_MAX_HEAD = 64 * 1024          # an HTTP head longer than this is no WebSocket handshake
_HANDSHAKE_TIMEOUT_S = 10.0


def _split_head(data: bytes) -> tuple[bytes, bytes] | None:
    end = data.find(b'\r\n\r\n')
    return None if end < 0 else (data[:end + 4], data[end + 4:])


def _read_head(sock: socket.socket) -> tuple[bytes, bytes]:
    """(the HTTP head up to and with its blank line, the bytes read past it)."""
    data = b''
    while True:
        split = _split_head(data)
        if split is not None:
            return split
        if len(data) > _MAX_HEAD:
            raise ConnectionError('HTTP head too long')
        chunk = sock.recv(4096)
        if not chunk:
            raise ConnectionError('closed during the handshake')
        data += chunk


def _protocols(head: bytes) -> list[str]:
    """The subprotocols a head names (every Sec-WebSocket-Protocol line, comma-separated)."""
    out = []
    for line in head.decode('latin-1').split('\r\n')[1:]:
        name, sep, value = line.partition(':')
        if sep and name.strip().lower() == _HEADER:
            out += [v.strip() for v in value.split(',') if v.strip()]
    return out


def _with_protocol(head: bytes, protocols: list[str]) -> bytes:
    """head with its Sec-WebSocket-Protocol lines replaced by one naming protocols."""
    lines = head.decode('latin-1').split('\r\n')
    kept = [line for line in lines[1:] if line and
            line.partition(':')[0].strip().lower() != _HEADER]
    return '\r\n'.join([lines[0], *kept, f'Sec-WebSocket-Protocol: {", ".join(protocols)}',
                        '', '']).encode('latin-1')


def request_for_sdk(head: bytes) -> tuple[bytes, bool]:
    """The client's handshake as the sdk accepts it, and whether the answer must be renamed
    (the client asked for foxglove.websocket.v1 and not for foxglove.sdk.v1)."""
    asked = _protocols(head)
    if WEBSOCKET_V1 not in asked or SDK in asked:
        return head, False
    return _with_protocol(head, [SDK if p == WEBSOCKET_V1 else p for p in asked]), True


def answer_for_client(head: bytes) -> bytes:
    """The sdk's answer to a renamed request, naming foxglove.websocket.v1 (a 101 that chose
    foxglove.sdk.v1); any other answer (a 400) unchanged."""
    status = head.split(b'\r\n', 1)[0].split()
    if len(status) < 2 or status[1] != b'101' or _protocols(head) != [SDK]:
        return head
    return _with_protocol(head, [WEBSOCKET_V1])


class SubprotocolFront:
    """Listens on (host, port) (port 0: any free one; .port tells which) and, once started,
    relays each connection to the WebSocket server at upstream = (host, port), renaming the
    subprotocol in the handshake as above. An unusable address raises OSError at construction;
    clients that connect before start() wait in the listen backlog."""

    def __init__(self, host: str, port: int):
        self._listener = socket.create_server((host, port))
        self.port = self._listener.getsockname()[1]
        self._upstream: tuple[str, int] | None = None
        self._lock = threading.Lock()
        self._open: set[socket.socket] = set()
        self._closed = False
        self._thread = threading.Thread(target=self._accept, name='foxglove-front', daemon=True)

    def start(self, upstream: tuple[str, int]) -> None:
        self._upstream = upstream
        self._thread.start()

    def _accept(self) -> None:
        while True:
            try:
                client, _ = self._listener.accept()
            except OSError:          # closed by close()
                return
            threading.Thread(target=self._relay, args=(client,), name='foxglove-relay',
                             daemon=True).start()

    def _track(self, *socks: socket.socket) -> bool:
        with self._lock:
            if self._closed:
                return False
            self._open.update(socks)
            return True

    def _relay(self, client: socket.socket) -> None:
        upstream: socket.socket | None = None
        try:
            client.settimeout(_HANDSHAKE_TIMEOUT_S)
            head, rest = _read_head(client)
            request, rename = request_for_sdk(head)
            assert self._upstream is not None, 'start() gave the upstream before any relay'
            upstream = socket.create_connection(self._upstream, timeout=_HANDSHAKE_TIMEOUT_S)
            if not self._track(client, upstream):
                return
            upstream.sendall(request + rest)
            answer, rest = _read_head(upstream)
            client.sendall((answer_for_client(answer) if rename else answer) + rest)
            client.settimeout(None)
            upstream.settimeout(None)
            for s in (client, upstream):
                s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            self._splice(client, upstream)
        except OSError:
            pass          # a client that went away or never spoke WebSocket: its own problem
        finally:
            with self._lock:
                self._open.discard(client)
                self._open.discard(upstream)
            for end in (client, upstream):
                if end is not None:
                    end.close()

    @staticmethod
    def _splice(a: socket.socket, b: socket.socket) -> None:
        """Bytes both ways until either side closes."""
        other = {a: b, b: a}
        while True:
            ready, _, _ = select.select([a, b], [], [])
            for s in ready:
                data = s.recv(65536)
                if not data:
                    return
                other[s].sendall(data)

    def close(self) -> None:
        with self._lock:
            self._closed = True
            socks = list(self._open)
        try:
            self._listener.shutdown(socket.SHUT_RDWR)    # wakes the accepting thread
        except OSError:
            pass
        self._listener.close()
        for s in socks:
            try:
                s.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass
        if self._thread.is_alive():
            self._thread.join(timeout=5)
