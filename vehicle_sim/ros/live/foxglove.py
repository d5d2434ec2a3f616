"""The optional Foxglove WebSocket server (foxglove-sdk from PyPI): Foxglove (app or web) connects
to ws://host:port and sees every topic of the node with its ROS 2 schema, live, without ROS tools.

Each topic is a channel with message encoding `cdr` and a `ros2msg` schema named by the ROS type
(std_msgs/msg/Float64, ...; the text with its dependencies, from vehicle_sim.msg_definitions: the
same schemas the bags carry), so a client decodes exactly the bytes DDS carries. Messages are
logged only while a client subscribes to their channel (no cost otherwise), with log time = the
message's simulation time. The server advertises the `time` capability and broadcasts simulation
time (so Foxglove's clock follows /clock: real time, free running or lockstep alike).

foxglove-sdk speaks the Foxglove WebSocket protocol v1 under the subprotocol name
`foxglove.sdk.v1` only; Foxglove's own client library, foxglove_bridge's clients and Lichtblick
ask for `foxglove.websocket.v1`. So the sdk listens on a private loopback port and a
SubprotocolFront (subprotocols.py) serves the public one, accepting both names.
"""
from __future__ import annotations

from ... import msg_definitions
from ...params import ParameterError
from .subprotocols import SubprotocolFront


class FoxgloveServer:
    """A foxglove-sdk WebSocket server with one channel per topic, in its own foxglove Context."""

    def __init__(self, host: str, port: int, name: str):
        try:
            import foxglove
        except ImportError:
            raise ParameterError("parameter 'foxglove.port' is set but the foxglove-sdk package "
                                 'is not installed (pip install foxglove-sdk)') from None
        self._fg = foxglove
        self.context = foxglove.Context()
        # the public port first: one that is taken fails here, before the sdk starts
        self.front = SubprotocolFront(host, port)
        try:
            self.server = foxglove.start_server(name=name, host='127.0.0.1', port=0,
                                                context=self.context,
                                                capabilities=[foxglove.Capability.Time])
        except BaseException:
            self.front.close()
            raise
        self.front.start(('127.0.0.1', self.server.port))
        self.port = self.front.port
        self._channels: dict[str, foxglove.Channel] = {}

    def add_channel(self, topic: str, type_name: str) -> None:
        encoding, text = msg_definitions.definition(type_name)
        schema = self._fg.Schema(name=type_name, encoding=encoding, data=text.encode())
        self._channels[topic] = self._fg.Channel(topic, schema=schema, message_encoding='cdr',
                                                 context=self.context)

    def wanted(self, topic: str) -> bool:
        """True when a client subscribes to topic (then log() sends; serialise only then)."""
        channel = self._channels.get(topic)
        return channel is not None and channel.has_sinks()

    def log(self, topic: str, cdr: bytes | bytearray | memoryview, log_time_ns: int) -> None:
        channel = self._channels.get(topic)
        if channel is not None and channel.has_sinks():
            channel.log(bytes(cdr), log_time=int(log_time_ns))

    def broadcast_time(self, t_ns: int) -> None:
        self.server.broadcast_time(int(t_ns))

    def close(self) -> None:
        for channel in self._channels.values():
            channel.close()
        self.front.close()
        self.server.stop()
