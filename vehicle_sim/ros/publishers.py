"""The node's output publishers: each output goes out over DDS only while someone subscribes.

The Session records every output at every publish boundary from the model outputs whether or not
it is published, so the bag is the same with or without subscribers; what this saves is the DDS
publish (serialised bytes handed to the middleware, ~3-5 us of Python and C per topic and period)
for the topics nobody listens to, which at 20+ output topics was most of the node's per-period
cost (bench/node_cpu.py, BENCHMARKS.md "Per-period cost").

Who subscribes is read from the middleware (`get_subscription_count`, a C call of ~0.3 us on the
publisher's handle) and cached: the pacing thread refreshes the cache at most every REFRESH_S of
wall time before it steps (every publish period at real time), so a subscriber that appears
mid-run receives the outputs from the next publish boundary after DDS matched it (one period at
real time; within REFRESH_S of wall time when free running).

The publishers are created without rclpy's default QoS event handlers (incompatible QoS, type):
each handler is a waitable the SingleThreadedExecutor re-adds to its wait set on every wake-up,
and with ~30 publishers they cost ~250 us of the ~400 us of Python per wake-up (holding the GIL
the pacing thread needs). The subscribing side still reports an incompatible QoS or type in its
own process (its handlers are rclpy's defaults).
"""
from __future__ import annotations

import math
import time
from typing import Any

from rclpy.event_handler import PublisherEventCallbacks

REFRESH_S = 0.005        # wall seconds between two reads of the subscription counts (at most)


def quiet_publisher(node, msg_class, topic: str, qos):
    """node.create_publisher without rclpy's default QoS event handlers (see the module doc)."""
    return node.create_publisher(msg_class, topic, qos,
                                 event_callbacks=PublisherEventCallbacks(
                                     use_default_callbacks=False))


class OutputPublishers:
    """name -> publisher, publishing a message only while the cached subscription count of its
    topic is non-zero. `refresh` (pacing thread) updates the cache; `publish` reads it."""

    def __init__(self, node, qos):
        self.node, self.qos = node, qos
        self.pubs: dict[str, Any] = {}
        self.subscribed: dict[str, bool] = {}
        self._handles: list[tuple[str, Any]] = []
        self._refreshed = -math.inf

    def add(self, name: str, msg_class, topic: str, qos=None):
        """A publisher of `name` on `topic` (qos: the outputs' QoS unless given)."""
        pub = quiet_publisher(self.node, msg_class, topic, self.qos if qos is None else qos)
        self.pubs[name] = pub
        self._handles.append((name, pub.handle))
        self.subscribed[name] = pub.get_subscription_count() > 0
        return pub

    def refresh(self, now: float | None = None, force: bool = False) -> None:
        """Read the subscription counts again if REFRESH_S passed since the last read (or force).
        Call from the thread that publishes, before it steps (the node's pacing thread)."""
        now = time.monotonic() if now is None else now
        if not force and now - self._refreshed < REFRESH_S:
            return
        self._refreshed = now
        subscribed = self.subscribed
        for name, handle in self._handles:
            subscribed[name] = handle.get_subscription_count() > 0

    def publish(self, name: str, msg) -> bool:
        """Publish msg (a message or its CDR bytes) if someone subscribes; False if unknown."""
        pub = self.pubs.get(name)
        if pub is None:
            return False
        if self.subscribed[name]:
            pub.publish(msg)
        return True

    def any_subscribed(self, exclude: tuple[str, ...] = ()) -> bool:
        return any(v for name, v in self.subscribed.items() if name not in exclude)
