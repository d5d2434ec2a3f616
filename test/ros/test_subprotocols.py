"""The WebSocket front that serves foxglove-sdk under both names of the Foxglove protocol v1
(vehicle_sim/ros/live/subprotocols.py): the handshake rewrite on hand-written RFC 6455 heads, then
a real foxglove-sdk server behind it, reached by a plain WebSocket client (websockets) asking for
each name. Foxglove's own client library: test_foxglove_client.py."""
from __future__ import annotations

import asyncio
import json

import pytest

from vehicle_sim.ros.live import subprotocols

# RFC 6455 section 1.3's opening handshake, with the subprotocol lines varied
KEY = 'Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ=='
REQUEST = ('GET / HTTP/1.1\r\nHost: 127.0.0.1:8765\r\nUpgrade: websocket\r\nConnection: Upgrade'
           f'\r\n{KEY}\r\n{{protocols}}Sec-WebSocket-Version: 13\r\n\r\n')
ANSWER = ('HTTP/1.1 101 Switching Protocols\r\nconnection: Upgrade\r\nupgrade: websocket\r\n'
          'sec-websocket-accept: s3pPLMBiTxaQ9kYGzzhZRbK+xOo=\r\n{protocols}\r\n')


def request(*lines: str) -> bytes:
    return REQUEST.format(protocols=''.join(f'{line}\r\n' for line in lines)).encode()


def test_websocket_v1_request_is_renamed_and_nothing_else():
    head, rename = subprotocols.request_for_sdk(
        request('Sec-WebSocket-Protocol: foxglove.websocket.v1'))
    assert rename
    assert head == (b'GET / HTTP/1.1\r\nHost: 127.0.0.1:8765\r\nUpgrade: websocket\r\n'
                    b'Connection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n'
                    b'Sec-WebSocket-Version: 13\r\nSec-WebSocket-Protocol: foxglove.sdk.v1\r\n\r\n')


def test_several_protocols_and_lines_keep_their_order():
    head, rename = subprotocols.request_for_sdk(
        request('sec-websocket-protocol: x.v2, foxglove.websocket.v1', 'Sec-WebSocket-Protocol: y'))
    assert rename and head.endswith(b'Sec-WebSocket-Protocol: x.v2, foxglove.sdk.v1, y\r\n\r\n')


@pytest.mark.parametrize('lines', [
    ('Sec-WebSocket-Protocol: foxglove.sdk.v1',),
    ('Sec-WebSocket-Protocol: foxglove.websocket.v1, foxglove.sdk.v1',),
    ('Sec-WebSocket-Protocol: other.v1',),
    (),
])
def test_other_requests_pass_unchanged(lines):
    head = request(*lines)
    assert subprotocols.request_for_sdk(head) == (head, False)


def test_answer_names_the_protocol_asked_for():
    sdk = ANSWER.format(protocols='sec-websocket-protocol: foxglove.sdk.v1\r\n').encode()
    assert subprotocols.answer_for_client(sdk) == ANSWER.format(
        protocols='Sec-WebSocket-Protocol: foxglove.websocket.v1\r\n').encode()
    refused = b'HTTP/1.1 400 Bad Request\r\ncontent-length: 45\r\n\r\n'
    assert subprotocols.answer_for_client(refused) == refused


def test_sdk_server_behind_the_front_serves_both_names():
    pytest.importorskip('foxglove')
    websockets = pytest.importorskip('websockets')
    from vehicle_sim.ros.live.foxglove import FoxgloveServer

    server = FoxgloveServer('127.0.0.1', 0, 'front_test')
    server.add_channel('/yaw_rate', 'std_msgs/msg/Float64')
    url = f'ws://127.0.0.1:{server.port}'

    async def first_messages(protocol: str) -> tuple[str, list[dict]]:
        async with websockets.connect(url, subprotocols=[protocol]) as ws:
            got = [json.loads(await ws.recv()) for _ in range(2)]   # serverInfo, advertise
            return ws.subprotocol, got

    try:
        for protocol in (subprotocols.WEBSOCKET_V1, subprotocols.SDK):
            chosen, got = asyncio.run(first_messages(protocol))
            assert chosen == protocol
            assert [m['op'] for m in got] == ['serverInfo', 'advertise']
            assert 'time' in got[0]['capabilities']
            assert [c['topic'] for c in got[1]['channels']] == ['/yaw_rate']
        with pytest.raises(websockets.exceptions.InvalidStatus) as refused:
            asyncio.run(first_messages('other.v1'))
        assert refused.value.response.status_code == 400
    finally:
        server.close()
