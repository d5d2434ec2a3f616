"""What the parts of VehicleSimNode (ParamsBridge, PacingLoop, LockstepPeriods) use of the node
and of each other, declared once for the type checker: `NodeHost` is an rclpy Node with the
attributes node.py sets in _build() and the methods each part provides the others.

At run time NodeHost is plain `object`, so the parts stay mixins with no base of their own and
VehicleSimNode's method order is that of its bases as listed in node.py.
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Any, Callable

if TYPE_CHECKING:
    import threading

    from rclpy.node import Node

    from ..bags.writer import Recorder
    from ..params import Params
    from ..session import Session
    from .lockstep import Lockstep
    from .publishers import OutputPublishers

    class NodeHost(Node):
        # set by VehicleSimNode._build (node.py)
        session: Session
        params: Params
        _latest: Params                  # the latest accepted stepping parameters
        _params_source: str
        _file_values: dict[str, Any]
        _recorder: Recorder | None
        _outputs: OutputPublishers
        _subs_by_name: dict[str, Any]
        _h: float                        # s, the physics step
        _anchor: tuple[float, int, float]   # (wall time, step, real-time factor) paced from
        _lockstep: Lockstep
        _last_msgs: dict[str, Any]
        _lockstep_open: bool
        _stop: threading.Event           # PacingLoop._init_pacing
        # provided by PacingLoop
        _step_now: Callable[[], int | None]
        _diagnostics_tick: Callable[..., None]
        # provided by LockstepPeriods
        _leave_lockstep: Callable[[], None]
        _lockstep_period: Callable[[], None]
        _lockstep_warnings: Callable[[], list[str]]
else:
    NodeHost = object
