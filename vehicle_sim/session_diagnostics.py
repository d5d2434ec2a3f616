"""A Session's /diagnostics status (no ROS imports): the level, the one-line message and the
key/value pairs the node publishes (and records) once a second.

Level: OK; WARN for inputs rejected or saturated since the last status, a curve list waiting
for its partner, a warning status bit (beyond the linear range, ...) or a driver's warning;
ERROR for an unstable status bit (model.STATUS_UNSTABLE) or a recording that stopped.
"""
from __future__ import annotations

from typing import Any, Mapping

from . import model

LEVEL_OK, LEVEL_WARN, LEVEL_ERROR = 0, 1, 2


def summary(s: Any, fresh_rejections: int, fresh_saturations: int,
            held: Mapping[str, Any], extra: Mapping[str, Any] | None = None,
            warnings: list[str] | tuple = ()) -> tuple[int, str, list[tuple[str, str]]]:
    """(level, message, [(key, value)]) of s, a vehicle_sim.session.Session (read only: its
    counters, status and inputs; not imported: the Session imports this module); fresh_*
    count the inputs rejected and saturated since the last status, held the curve lists
    waiting for their partner."""
    level, notes = LEVEL_OK, list(warnings)
    if notes:
        level = LEVEL_WARN
    if fresh_rejections:
        level = max(level, LEVEL_WARN)
        notes.append(f'{fresh_rejections} input(s) rejected: {s.last_rejection}')
    if fresh_saturations:
        level = max(level, LEVEL_WARN)
        notes.append(f'{fresh_saturations} input(s) saturated: {s.last_saturation}')
    for bit, text in model.STATUS_NAMES.items():
        if s.status & bit and bit != model.STATUS_LOW_SPEED:
            bad = bool(bit & model.STATUS_UNSTABLE)
            level = max(level, LEVEL_ERROR if bad else LEVEL_WARN)
            notes.append(text)
    if held:
        level = max(level, LEVEL_WARN)
        notes.append('curve change waiting for its partner list: ' + ', '.join(
            f'{name} has {len(value)} values' for name, value in held.items()))
    if s.timed_out and s.params.node.timeout_action == 'release':
        notes.append('steering command timed out: wheel released')
    if s.recorder_error:
        level = LEVEL_ERROR
        notes.append(s.recorder_error)
    u = s.sim.u
    values = [
        ('sim_time_s', f'{s.time:.6f}'), ('step', str(s.k)),
        ('physics_rate_hz', f'{s.params.simulation.physics_rate_hz:g}'),
        ('publish_rate_hz', f'{s.params.node.publish_rate_hz:g}'),
        ('publishes', str(s.publishes)),
        ('mode', 'torque' if u[model.U_MODE] == model.MODE_TORQUE else 'angle'),
        ('commands_applied', str(s.commands_applied)),
        ('rejected_inputs', str(s.rejected_total)),
        *[(f'rejected.{name}', str(n)) for name, n in s.rejected.items()],
        ('last_rejection', s.last_rejection),
        ('saturated_inputs', str(sum(s.saturated.values()))),
        ('last_saturation', s.last_saturation),
        ('command_timed_out', str(s.timed_out).lower()),
        ('command_timeouts', str(s.timeouts)),
        ('status', str(s.status)),
        ('status_text', ', '.join(t for b, t in model.STATUS_NAMES.items()
                                  if s.status & b) or 'ok'),
        ('param_changes', str(s.param_changes)), ('resets', str(s.resets)),
        ('recording', str(s.recorder is not None).lower()),
        ('recorder_error', s.recorder_error),
    ]
    values += [(key, str(value)) for key, value in (extra or {}).items()]
    return level, '; '.join(notes) if notes else 'ok', values
