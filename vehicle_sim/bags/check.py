"""Offline check of a vehicle_sim bag: re-simulate from the bag alone and compare every output.

What the bag provides (docs/design.md, "What a bag holds"):

* metadata record ``vehicle_sim``: ``params_yaml``, ``initial_state`` (JSON list), ``start_step``,
  ``physics_rate_hz``; records ``vehicle_sim.params_change`` (``step``, ``params_yaml``) and
  ``vehicle_sim.reset`` (``step``, ``initial_state``) for changes mid-run;
* topic ``applied_inputs`` (Float64MultiArray [k, u_0 .. u_{NU-1}]) at every change of u.

At each boundary k, as the Session does: a reset sets x_k = x_0, a parameter change sets P, an
applied-inputs record sets u_k; the outputs at k are outputs(x_k, u_k, P); then x_{k+1} =
step(x_k, u_k, P, h). Between changes the physics runs in one ``model.run`` call per span (with
its output decimation when the recorded stamps are evenly spaced), so a 10-minute bag takes a
fraction of a second to re-simulate.

Compared signals (every one the bag has): the Float64 output topics named after
``model.OUTPUT_NAMES`` (yaw_rate, sideslip_angle, steering_wheel_torque, steering_wheel_angle,
lateral_acceleration, ...), and the numeric fields of odom (nav_msgs/Odometry), imu
(sensor_msgs/Imu), steering/joint_states and the EPS controller's one-joint states
torsion_bar_torque, motor_torque, rack_force, steering_wheel_rate (sensor_msgs/JointState,
topics.JOINT_TOPICS) as vehicle_sim.ros.messages fills them, plus their header stamps against the
log times. Bags from before the EPS motor (7 inputs, 15 or 19 states) re-simulate with its
command and states at 0.

Tolerance: a signal passes when max|recorded - re-simulated| <= RTOL * max|recorded| (RTOL = 1e-9,
i.e. relative to the signal's peak, so zero crossings do not blow up the ratio); a signal that
is zero throughout must match exactly. The re-simulation runs the same compiled kernels on the
same inputs, so a consistent bag normally matches bit for bit (error 0).
"""
from __future__ import annotations

import json
import math
import posixpath
from dataclasses import dataclass, field

import numpy as np

from .. import model
from ..params import ParameterError, Params, flat_from_yaml_text, from_flat
from ..topics import JOINT_TOPICS
from .reader import BagError, BagReader, Table
from .recover import RECOVERED, span_text

RTOL = 1e-9
APPLIED_INPUTS = 'applied_inputs'


@dataclass
class Signal:
    name: str
    times: np.ndarray          # ns
    recorded: np.ndarray
    simulated: np.ndarray
    max_error: float = 0.0
    peak: float = 0.0
    relative: float = 0.0
    ok: bool = True


@dataclass
class CheckResult:
    signals: list = field(default_factory=list)
    ok: bool = True
    steps: int = 0
    input_changes: int = 0
    notes: list = field(default_factory=list)
    incomplete: str = ''       # why part of the bag could not be re-simulated (then not ok)


@dataclass
class Run:
    params: Params
    x0: np.ndarray
    start_step: int
    h: float
    h_ns: int
    events: dict                 # step -> {'u': array, 'P': Params, 'x0': array}
    last_input_step: int


def _params(text: str, where: str) -> Params:
    try:
        return from_flat(flat_from_yaml_text(text, source=where), source=where)
    except ParameterError as exc:
        raise BagError(f'{where}: {exc}') from None


def _state(text: str, where: str) -> np.ndarray:
    try:
        x = np.array(json.loads(text), dtype=float)
    except (ValueError, TypeError):
        raise BagError(f'{where}: initial_state is not a JSON list of numbers') from None
    if x.shape in ((model.NX_LINEAR,), (model.NX_RK,), (model.X_LON,)):
        # a bag from before the nonlinear tyres' states, the EPS motor's or the force
        # model's: they start at 0 (the actuator at rest; a speed_lag car never reads the
        # force model's)
        x = np.concatenate([x, np.zeros(model.NX - x.size)])
    if x.shape != (model.NX,):
        raise BagError(f'{where}: initial_state has {x.size} values, the model has {model.NX} '
                       'states (bag from another model version?)')
    return x


def load_run(bag: BagReader, inputs: Table | None) -> Run:
    """Parameters, initial state and the per-step changes, from the bag's records."""
    heads = bag.metadata_named('vehicle_sim')
    if not heads:
        raise BagError(f'{bag.path}: not a vehicle_sim bag (no "vehicle_sim" metadata record)')
    head = heads[0]
    for key in ('params_yaml', 'initial_state'):
        if key not in head:
            raise BagError(f'{bag.path}: "vehicle_sim" metadata record has no {key!r}')
    params = _params(head['params_yaml'], 'vehicle_sim.params_yaml')
    x0 = _state(head['initial_state'], 'vehicle_sim.initial_state')
    rate = params.simulation.physics_rate_hz
    if 'physics_rate_hz' in head:
        try:
            rate = float(head['physics_rate_hz'])
        except ValueError:
            raise BagError(f'{bag.path}: physics_rate_hz {head["physics_rate_hz"]!r} is not a '
                           'number') from None
    h = 1.0 / rate
    h_ns = round(1e9 / rate)
    try:
        start = int(head.get('start_step', '0'))
    except ValueError:
        raise BagError(f'{bag.path}: start_step {head["start_step"]!r} is not an integer') \
            from None
    events: dict[int, dict] = {}

    def at(k: int) -> dict:
        return events.setdefault(k, {})

    for rec in bag.metadata_named('vehicle_sim.params_change'):
        try:
            k = int(rec['step'])
        except (KeyError, ValueError):
            raise BagError(f'{bag.path}: vehicle_sim.params_change record without a step') \
                from None
        at(k)['P'] = _params(rec.get('params_yaml', ''), f'params_change at step {k}')
    for rec in bag.metadata_named('vehicle_sim.reset'):
        try:
            k = int(rec['step'])
        except (KeyError, ValueError):
            raise BagError(f'{bag.path}: vehicle_sim.reset record without a step') from None
        at(k)['x0'] = _state(rec.get('initial_state', ''), f'reset at step {k}')
    last = start
    if inputs is not None and len(inputs.times):
        cols = [inputs.columns.get(f'data[{i}]') for i in range(1 + model.NU)]
        for before in (model.NU_BEFORE_EPS, model.NU_BEFORE_COAST, model.NU_BEFORE_LON):
            if cols[1 + before] is None and all(c is not None for c in cols[:1 + before]):
                # a bag from before the EPS motor input (its commands were 0) or
                # from before coasting (its speed followed speed_cmd: U_COAST 0) or before
                # the force model (speed_cmd drove: U_LON_SOURCE 0)
                cols[1 + before:] = [np.zeros(len(inputs.times))] * (model.NU - before)
        present = [c for c in cols if c is not None]
        if len(present) != len(cols):
            raise BagError(f'{bag.path}: {APPLIED_INPUTS} messages do not hold [k, u_0 .. '
                           f'u_{model.NU - 1}]')
        ks = present[0]
        kk = np.rint(ks).astype(np.int64)
        if (kk != ks).any():
            raise BagError(f'{bag.path}: {APPLIED_INPUTS} step index is not an integer')
        if (kk * h_ns != inputs.times).any():
            bad = int(np.argmax(kk * h_ns != inputs.times))
            raise BagError(f'{bag.path}: {APPLIED_INPUTS} record for step {kk[bad]} is logged at '
                           f'{inputs.times[bad]} ns, not at t_k = {kk[bad] * h_ns} ns')
        U = np.stack(present[1:], axis=1)
        for k, u in zip(kk.tolist(), U):
            at(k)['u'] = u.copy()
        last = int(kk.max())
    return Run(params, x0, start, h, h_ns, events, last)


def resimulate(run: Run, steps: np.ndarray) -> np.ndarray:
    """Outputs (len(steps), NY) at the given sorted, unique boundary steps."""
    Y = np.empty((len(steps), model.NY))
    x = run.x0.copy()
    P = model.pack(run.params)
    u = model.inputs(speed=x[model.X_SPEED])
    h = run.h
    y = np.empty(model.NY)
    none = np.empty((0, model.NY))
    k = run.start_step
    if len(steps) and steps[0] < k:
        raise BagError(f'output recorded at step {int(steps[0])}, before the start step {k}')
    change_steps = sorted(s for s in run.events if s >= k)
    end = int(steps[-1]) if len(steps) else k
    bounds = [s for s in change_steps if k < s <= end] + [end + 1]
    i = 0                          # next row of Y / steps
    n_steps = len(steps)
    U1 = u.reshape(1, model.NU)
    for b in bounds:
        # apply the events at boundary k (if any), then run the span [k, b)
        ev = run.events.get(k)
        if ev:
            if 'x0' in ev:
                x[:] = ev['x0']
                u = model.inputs(speed=x[model.X_SPEED])
            if 'P' in ev:
                P = model.pack(ev['P'])
            if 'u' in ev:
                u = np.array(ev['u'], dtype=float)
            U1 = u.reshape(1, model.NU)
        j = i
        while j < n_steps and steps[j] < b:
            j += 1
        want = steps[i:j]
        if len(want):
            if want[0] > k:
                model.run(x, U1, P, h, int(want[0] - k), none, 1)
                k = int(want[0])
            model.outputs(x, u, P, y)
            Y[i] = y
            rest = want[1:]
            if len(rest):
                gaps = np.diff(want)
                g = int(gaps[0])
                if (gaps == g).all():
                    rows = Y[i + 1:j]
                    model.run(x, U1, P, h, int(rest[-1] - k), rows, g)
                    k = int(rest[-1])
                else:
                    for r, s in enumerate(rest.tolist(), start=i + 1):
                        model.run(x, U1, P, h, s - k, none, 1)
                        k = s
                        model.outputs(x, u, P, y)
                        Y[r] = y
            i = j
        if b <= end:
            if b > k:
                model.run(x, U1, P, h, b - k, none, 1)
            k = b
    return Y


# ---------------------------------------------------------------- signal map

def _expected(type_name: str, field_name: str, Y: np.ndarray, base: str = 'joint_states'):
    """The model-side value of one message field (vehicle_sim.ros.messages), or None if unknown;
    base: the topic's last name component (which JointState it is)."""
    yaw = Y[:, model.Y_YAW]
    v, beta = Y[:, model.Y_SPEED], Y[:, model.Y_SIDESLIP]
    if type_name == 'nav_msgs/msg/Odometry':
        return {
            'pose.pose.position.x': lambda: Y[:, model.Y_POS_X],
            'pose.pose.position.y': lambda: Y[:, model.Y_POS_Y],
            'pose.pose.orientation.z': lambda: np.sin(0.5 * yaw),
            'pose.pose.orientation.w': lambda: np.cos(0.5 * yaw),
            'twist.twist.linear.x': lambda: v * np.cos(beta),
            'twist.twist.linear.y': lambda: v * np.sin(beta),
            'twist.twist.angular.z': lambda: Y[:, model.Y_YAW_RATE],
        }.get(field_name)
    if type_name == 'sensor_msgs/msg/Imu':
        a_t, a_y = Y[:, model.Y_LON_ACC], Y[:, model.Y_LAT_ACC]
        return {
            'orientation.z': lambda: np.sin(0.5 * yaw),
            'orientation.w': lambda: np.cos(0.5 * yaw),
            'angular_velocity.z': lambda: Y[:, model.Y_YAW_RATE],
            'linear_acceleration.x': lambda: a_t - (a_y - a_t * beta) * beta,
            'linear_acceleration.y': lambda: a_y,
        }.get(field_name)
    joint = next((fields for topic, fields in JOINT_TOPICS.values() if topic == base), None)
    if type_name == 'sensor_msgs/msg/JointState' and joint is not None:
        # the EPS controller's one-joint states (topics.JOINT_TOPICS)
        i = {'position[0]': 0, 'velocity[0]': 1, 'effort[0]': 2}.get(field_name)
        return None if i is None else (lambda: Y[:, model.OUTPUT_NAMES.index(joint[i])])
    if type_name == 'sensor_msgs/msg/JointState':
        return {
            'position[0]': lambda: Y[:, model.Y_SW_ANGLE],
            'position[1]': lambda: Y[:, model.Y_RW_ANGLE],
            'velocity[0]': lambda: Y[:, model.Y_SW_RATE],
            'velocity[1]': lambda: Y[:, model.Y_RW_RATE],
            'effort[0]': lambda: Y[:, model.Y_SW_TORQUE],
            'effort[1]': lambda: Y[:, model.Y_ALIGNING_TORQUE],
        }.get(field_name)
    return None


STRUCTURED = ('nav_msgs/msg/Odometry', 'sensor_msgs/msg/Imu', 'sensor_msgs/msg/JointState')


def output_topics(bag: BagReader) -> list[str]:
    """The bag's topics that check compares."""
    out = []
    for name, t in bag.topics.items():
        base = posixpath.basename(name)
        if t.type == 'std_msgs/msg/Float64' and base in model.OUTPUT_NAMES:
            out.append(name)
        elif t.type in STRUCTURED:
            out.append(name)
    return out


def _compare(name, times, rec, sim, rtol) -> Signal:
    rec = np.asarray(rec, dtype=float)
    sim = np.asarray(sim, dtype=float)
    both_nan = np.isnan(rec) & np.isnan(sim)
    diff = np.where(both_nan, 0.0, np.abs(rec - sim))
    diff = np.where(np.isnan(diff), np.inf, diff)
    err = float(diff.max()) if len(diff) else 0.0
    finite = rec[np.isfinite(rec)]
    peak = float(np.abs(finite).max()) if len(finite) else 0.0
    rel = err / peak if peak > 0 else (0.0 if err == 0 else math.inf)
    return Signal(name, times, rec, sim, err, peak, rel, rel <= rtol)


def recovered_losses(bag: BagReader) -> list[tuple[int, int | None, str]]:
    """(from_ns, to_ns or None, file) of every log-time range `recover` could not keep."""
    out = []
    for rec in bag.metadata_named(RECOVERED):
        try:
            for item in json.loads(rec.get('lost', '[]')):
                out.append((int(item['from_ns']), item.get('to_ns'), rec.get('file', '?')))
        except (ValueError, TypeError, KeyError):
            raise BagError(f'{bag.path}: {RECOVERED} record: "lost" is not a list of '
                           'ranges') from None
    return sorted(out, key=lambda x: x[0])


def _before(tab: Table, cut: int) -> Table:
    keep = tab.times < cut
    return Table(tab.topic, tab.type, tab.times[keep], {k: v[keep] for k, v in tab.columns.items()})


def _cut_at_loss(bag: BagReader, tables: dict, topics: list, result: CheckResult) -> None:
    """Compare only what precedes the first range recover lost: the inputs applied in it are
    unknown, so every later output depends on steering and speed commands the bag lost."""
    losses = recovered_losses(bag)
    if not losses:
        return
    cut, to_ns, fname = losses[0]
    span = span_text(cut, to_ns)
    later = sum(int((tables[t].times >= cut).sum()) for t in topics)
    if not later:
        result.notes.append(f'recover lost the data of {span} in {fname}; nothing recorded '
                            'after it is left, so everything the bag holds is re-simulated')
        return
    for t in topics:
        tables[t] = _before(tables[t], cut)
    if not any(len(tables[t].times) for t in topics):
        raise BagError(f'{bag.path}: cannot re-simulate: recover lost the data of {span} in '
                       f'{fname} (the inputs applied there are unknown) and no output was '
                       'recorded before it')
    result.incomplete = (f'recover lost the data of {span} in {fname}: the inputs applied '
                         f'there are unknown, so the {later} output samples from '
                         f't = {cut * 1e-9:.3f} s on were not re-simulated')


def check(bag: BagReader, rtol: float = RTOL, progress=None) -> CheckResult:
    """Re-simulate and compare; see the module docstring. A bag `recover` salvaged with a loss
    is compared up to the loss only, and its result is not ok (`incomplete` says why)."""
    topics = output_topics(bag)
    if not bag.metadata_named('vehicle_sim'):
        raise BagError(f'{bag.path}: not a vehicle_sim bag (no "vehicle_sim" metadata record)')
    inputs_topic = next((t for t in bag.topics if posixpath.basename(t) == APPLIED_INPUTS), None)
    if inputs_topic is None:
        raise BagError(f'{bag.path}: no {APPLIED_INPUTS} topic: cannot re-simulate')
    want = topics + [inputs_topic]
    tables = bag.tables(want, **({'progress': progress} if progress else {}))
    run = load_run(bag, tables[inputs_topic])
    result = CheckResult(input_changes=len(tables[inputs_topic].times))
    _cut_at_loss(bag, tables, topics, result)
    all_t = [tables[t].times for t in topics if len(tables[t].times)]
    if not all_t:
        raise BagError(f'{bag.path}: no recorded outputs to compare')
    times = np.unique(np.concatenate(all_t))
    if (times % run.h_ns).any():
        bad = int(times[np.argmax(times % run.h_ns != 0)])
        raise BagError(f'{bag.path}: output logged at {bad} ns, not on the {run.h_ns} ns step grid')
    steps = times // run.h_ns
    Y = resimulate(run, steps)
    result.steps = int(steps[-1] - run.start_step)
    for topic in topics:
        tab = tables[topic]
        if not len(tab.times):
            continue
        rows = np.searchsorted(times, tab.times)
        Yt = Y[rows]
        if tab.type == 'std_msgs/msg/Float64':
            idx = model.OUTPUT_NAMES.index(posixpath.basename(topic))
            result.signals.append(_compare(topic, tab.times, tab.columns['data'], Yt[:, idx],
                                           rtol))
            continue
        sec, nsec = tab.columns.get('header.stamp.sec'), tab.columns.get('header.stamp.nanosec')
        if sec is not None and nsec is not None:
            stamp = sec.astype(np.int64) * 1_000_000_000 + nsec.astype(np.int64)
            result.signals.append(_compare(f'{topic} header.stamp', tab.times,
                                           stamp.astype(float), tab.times.astype(float), 0.0))
        for fname, col in tab.columns.items():
            fn = _expected(tab.type, fname, Yt, posixpath.basename(topic))
            if fn is None or col.dtype.kind not in 'fiu':
                continue
            result.signals.append(_compare(f'{topic} {fname}', tab.times, col, fn(), rtol))
    result.ok = all(s.ok for s in result.signals) and bool(result.signals) and \
        not result.incomplete
    return result


_FIELD_UNITS = (('position.', 'm'), ('orientation.', '-'), ('linear.', 'm/s'),
                ('angular.', 'rad/s'), ('angular_velocity', 'rad/s'),
                ('linear_acceleration', 'm/s^2'), ('position[', 'rad'), ('velocity[', 'rad/s'),
                ('effort[', 'N m'))


def signal_unit(name: str) -> str:
    """The SI unit of a compared signal ('/yaw_rate', '/odom twist.twist.linear.x', ...)."""
    topic, _, field = name.partition(' ')
    base = posixpath.basename(topic)
    if not field and base in model.OUTPUT_NAMES:
        return model.OUTPUT_UNITS[model.OUTPUT_NAMES.index(base)]
    for joint_topic, fields in JOINT_TOPICS.values():
        for key, output in zip(('position[0]', 'velocity[0]', 'effort[0]'), fields):
            if base == joint_topic and field == key:
                return model.OUTPUT_UNITS[model.OUTPUT_NAMES.index(output)]
    for key, unit in _FIELD_UNITS:
        if key in field:
            return unit
    return '-'


def plot(result: CheckResult, path: str, title: str = '') -> None:
    """Recorded (solid) and re-simulated (dashed) signals, one panel each, y axis labelled with
    the signal's unit; the error (recorded - re-simulated) as its own trace on the right axis.
    Plain tick labels (no offset like '+2.2222e1')."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    sigs = [s for s in result.signals if 'header.stamp' not in s.name]
    n = max(1, len(sigs))
    cols = 2 if n > 4 else 1
    rows = -(-n // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(7.5 * cols, 2.3 * rows), squeeze=False,
                             sharex=True)
    for ax, s in zip(axes.flat, sigs):
        t = s.times * 1e-9
        unit = signal_unit(s.name)
        ax.plot(t, s.recorded, lw=1.8, label='recorded')
        ax.plot(t, s.simulated, '--', lw=1.0, label='re-simulated')
        ax.set_ylabel(f'[{unit}]', fontsize=7)
        err_ax = ax.twinx()
        err_ax.plot(t, np.asarray(s.recorded, float) - np.asarray(s.simulated, float), lw=0.8,
                    color='tab:red', label='error')
        err_ax.set_ylabel(f'error [{unit}]', fontsize=7, color='tab:red')
        for a in (ax, err_ax):
            a.ticklabel_format(axis='y', useOffset=False)
            a.tick_params(labelsize=7)
        err_ax.tick_params(axis='y', colors='tab:red')
        ax.set_title(f'{s.name}  (max error {s.max_error:.3g} {unit}, rel {s.relative:.2g})'
                     + ('' if s.ok else '  MISMATCH'), fontsize=8,
                     color='black' if s.ok else 'red')
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[len(sigs):]:
        ax.axis('off')
    for ax in axes[-1]:
        ax.set_xlabel('simulation time [s]', fontsize=8)
    if sigs:
        lines = axes.flat[0].get_lines()
        axes.flat[0].legend(lines + [plt.Line2D([], [], color='tab:red', lw=0.8)],
                            ['recorded', 're-simulated', 'error (right axis)'], fontsize=7)
    fig.suptitle(title or 'vehicle_sim_bag check', fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 1 - 0.3 / (2.3 * rows)))
    fig.savefig(path, dpi=110)
    plt.close(fig)
