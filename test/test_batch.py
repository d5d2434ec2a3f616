"""Vectorised batch: model.run_batch of N different parameter sets and inputs
equals N single runs bit for bit, whatever else is in the batch (a diverging car included)."""
import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import helpers_model as H  # noqa: E402

from vehicle_sim import model as M  # noqa: E402

H_STEP = 1e-3
BOOST = {'steering.boost_torque': [0.0, 1.0, 3.0, 6.0],
         'steering.boost_assist': [0.0, 0.5, 4.0, 15.0],
         'steering.boost_speed': [0.0, 20.0, 40.0],
         'steering.boost_speed_factor': [2.0, 1.0, 0.6]}


def variants():
    """(params, x0, u) for a spread of cars: every level, tyre lag, assist, a boost curve over
    torque and speed, the Table 5.3-like variations of mass, inertia, stiffness, ratio, and an
    oversteering car above its critical speed (it diverges within the run)."""
    base = H.load('complex.yaml')
    sets = H.parameter_sets()
    out = []
    specs = [
        (base, {}),
        (base, {'steering.model': 'simple'}),
        (base, {'steering.model': 'analytic'}),
        (base, {'tyres.relaxation_length': 0.3}),
        (base, {'steering.model': 'simple', 'tyres.relaxation_length': 0.05}),
        (base, {'steering.assist_ratio': 2.0}),
        (base, BOOST),
        (base, {'vehicle.mass': 1400.0, 'vehicle.yaw_inertia': 2000.0}),
        (base, {'tyres.cornering_stiffness_front': 150000.0, 'steering.ratio': 13.0}),
        (base, {'steering.model': 'simple', 'steering.rack_damping': 300.0,
                'steering.wheel_inertia': 0.03}),
        (sets['neutral'], {}),
        (sets['oversteer'], {}),
    ]
    speeds = [22.2, 30.0, 10.0, 15.0, 40.0, 1.5, 8.0, 0.0, 55.0, 25.0, 20.0, 80.0]
    for k, ((p, over), v) in enumerate(zip(specs, speeds)):
        q = p.replace(**over) if over else p
        mode = M.MODE_TORQUE if k % 3 == 1 else M.MODE_ANGLE
        u = M.inputs(mode, steering_wheel_angle=0.02 * (1 + k % 4) * (-1) ** k,
                     steering_wheel_torque=1.5 * (-1) ** k, speed=v + (k % 5 - 2),
                     rear_steer_angle=0.001 * (k % 2), side_force=200.0 * (k % 3 - 1),
                     yaw_moment=-150.0 * (k % 2))
        out.append((q, M.initial_state(q, v), u))
    return out


def _batch(items, n_steps):
    X = np.array([x for _, x, _ in items])
    U = np.array([u for _, _, u in items])
    P = np.array([M.pack(p) for p, _, _ in items])
    M.run_batch(X, U, P, H_STEP, n_steps)
    return X


def _single(p, x0, u, n_steps):
    x = x0.copy()
    M.run(x, u.reshape(1, M.NU), M.pack(p), H_STEP, n_steps, np.zeros((0, M.NY)), 1)
    return x


def test_batch_equals_single_runs_bit_for_bit():
    items = variants()
    n = 3000
    X = _batch(items, n)
    for j, (p, x0, u) in enumerate(items):
        x = _single(p, x0, u, n)
        np.testing.assert_array_equal(X[j], x, err_msg=f'vehicle {j}')
        # the same through the Simulator object the node uses
        sim = M.Simulator(p)
        sim.x = x0.copy()
        sim.u = u.copy()
        sim.advance(n)
        np.testing.assert_array_equal(sim.x, x, err_msg=f'vehicle {j} (Simulator)')
    # the batch is not trivial: the oversteering car diverged, the others did not
    assert X[-1, M.X_DIVERGED] == 1.0
    assert np.all(X[:-1, M.X_DIVERGED] == 0.0)
    assert len({X[j, M.X_YAW_RATE] for j in range(len(items))}) == len(items)


def test_plain_blocks_equal_the_per_lane_interface_code():
    """A block whose cars leave the steering interfaces (EPS motor input, steer-by-wire, driver) unused skips their code (model._plain_lane);
    the same cars in a block with one EPS-commanded car run all of it per lane: equal states.
    So do cars that start with their actuators not yet marked at rest (a state of before the
    flags were set at rest: their first step runs the actuator update)."""
    items = variants()
    n = 2000
    X_plain = _batch(items, n)
    base = H.load('complex.yaml')
    eps_car = (base, M.initial_state(base, 20.0),
               M.inputs(M.MODE_ANGLE, steering_wheel_angle=0.01, speed=20.0, eps_motor_torque=0.5))
    X_mixed = _batch(items + [eps_car], n)
    assert X_mixed[-1, M.X_MOTOR_TORQUE] != 0.0            # that block ran the interface code
    np.testing.assert_array_equal(X_mixed[:len(items)], X_plain)
    unmarked = []
    for p, x0, u in items:
        x1 = x0.copy()
        x1[[M.X_MOTOR_SETTLED, M.X_RACK_REF_SETTLED, M.X_FEEDBACK_SETTLED]] = 0.0
        unmarked.append((p, x1, u))
    np.testing.assert_array_equal(_batch(unmarked, n), X_plain)


def test_single_run_returns_to_the_plain_code_when_the_motor_comes_to_rest():
    """One car: an EPS motor torque for 0.1 s, then none; the motor (no lag, 3 steps of dead
    time) comes back to rest exactly and the run goes on without the interface code. The same
    car beside a steer-by-wire car in a batch, whose block runs the interface code throughout,
    ends in the same state."""
    p = H.load('complex.yaml').replace(**{'steering.eps_bandwidth': 0.0,
                                          'steering.eps_dead_time_steps': 3})
    sbw = p.replace(**{'steering.system': 'steer_by_wire'})
    v, n_on, n = 25.0, 100, 1500
    u_on = M.inputs(M.MODE_ANGLE, steering_wheel_angle=0.02, speed=v, eps_motor_torque=1.0)
    u_off = u_on.copy()
    u_off[M.U_EPS_MOTOR_TORQUE] = 0.0
    U = np.array([u_on] * n_on + [u_off] * (n - n_on))
    x = M.initial_state(p, v)
    M.run(x, U, M.pack(p), H_STEP, n, np.zeros((0, M.NY)), 1)
    assert x[M.X_MOTOR_TORQUE] == 0.0 and x[M.X_MOTOR_SETTLED] == 1.0
    X = np.array([M.initial_state(p, v), M.initial_state(sbw, v)])
    P = np.array([M.pack(p), M.pack(sbw)])
    M.run_batch(X, np.array([u_on, u_on]), P, H_STEP, n_on)
    assert X[0, M.X_MOTOR_TORQUE] == 1.0
    M.run_batch(X, np.array([u_off, u_off]), P, H_STEP, n - n_on)
    np.testing.assert_array_equal(X[0], x)


def test_batch_in_chunks_equals_one_batch():
    items = variants()
    X1 = _batch(items, 1500)
    X = np.array([x for _, x, _ in items])
    U = np.array([u for _, _, u in items])
    P = np.array([M.pack(p) for p, _, _ in items])
    for chunk in (1, 499, 1000):
        M.run_batch(X, U, P, H_STEP, chunk)
    np.testing.assert_array_equal(X, X1)


@pytest.mark.parametrize('n_vehicles, levels', [
    (1, ('complex',)), (257, ('analytic', 'simple', 'complex')),
    # blocks of one steering level run that level's code only: full blocks and a partial one
    (2 * M.BLOCK + 3, ('analytic',)), (2 * M.BLOCK + 3, ('simple',)),
    (2 * M.BLOCK + 3, ('complex',))])
def test_large_batch_of_random_cars_equals_single_runs(n_vehicles, levels):
    """Many vehicles (more than threads and blocks, an odd count): each row equals its own
    single run."""
    rng = np.random.default_rng(12345)
    base = H.load('complex.yaml')
    items = []
    for k in range(n_vehicles):
        level = levels[k % len(levels)]
        p = base.replace(**{'steering.model': level,
                            'vehicle.mass': float(rng.uniform(1000, 2500)),
                            'vehicle.yaw_inertia': float(rng.uniform(1500, 4000)),
                            'tyres.cornering_stiffness_rear': float(rng.uniform(1.5e5, 3e5)),
                            'steering.assist_ratio': float(rng.uniform(1, 3))})
        v = float(rng.uniform(0, 50))
        u = M.inputs(M.MODE_ANGLE if k % 2 else M.MODE_TORQUE,
                     steering_wheel_angle=float(rng.uniform(-0.5, 0.5)),
                     steering_wheel_torque=float(rng.uniform(-3, 3)), speed=v)
        items.append((p, M.initial_state(p, v), u))
    n = 500
    X = _batch(items, n)
    for j in range(0, n_vehicles, max(1, n_vehicles // 40)):      # ~40 spot checks
        p, x0, u = items[j]
        np.testing.assert_array_equal(X[j], _single(p, x0, u, n), err_msg=f'vehicle {j}')


def test_batch_outputs_equal_single_outputs():
    """Outputs computed from the batch's final states equal those of the single runs."""
    items = variants()
    X = _batch(items, 800)
    for j, (p, x0, u) in enumerate(items):
        y_b, y_s = np.zeros(M.NY), np.zeros(M.NY)
        M.outputs(X[j], u, M.pack(p), y_b)
        M.outputs(_single(p, x0, u, 800), u, M.pack(p), y_s)
        np.testing.assert_array_equal(y_b, y_s)


# --------------------------------------------------------------------------------------------
# The kernels check their array shapes (numba does no bounds checking: a short array would be
# read or written past its end silently)
# --------------------------------------------------------------------------------------------
def _arrays():
    p = H.load('default.yaml')
    return M.initial_state(p), M.inputs(speed=20.0), M.pack(p)


def test_run_rejects_an_input_stream_shorter_than_the_run():
    x, u, P = _arrays()
    U = np.tile(u, (10, 1))
    with pytest.raises(ValueError, match=r'^model\.run: U needs one row per step \(or a single '
                       r'row\)$'):
        M.run(x, U, P, H_STEP, 20, np.zeros((0, M.NY)), 1)


STATE, INPUT, PARAMETERS = ('model: state vector must have NX entries',
                            'model: input vector must have NU entries',
                            'model: parameter vector must have NP entries (see pack())')


@pytest.mark.parametrize('what, message', [
    ('x', STATE), ('U', INPUT), ('P', PARAMETERS),
    ('Y', 'model.run: Y must be (rows, NY) and decimation >= 1'),
    ('decimation', 'model.run: Y must be (rows, NY) and decimation >= 1')])
def test_run_rejects_wrong_shapes(what, message):
    x, u, P = _arrays()
    U, Y, dec = u.reshape(1, M.NU), np.zeros((2, M.NY)), 1
    if what == 'x':
        x = x[:5].copy()
    elif what == 'U':
        U = np.zeros((1, M.NU - 2))
    elif what == 'P':
        P = P[:10].copy()
    elif what == 'Y':
        Y = np.zeros((2, 3))
    else:
        dec = 0
    with pytest.raises(ValueError) as err:
        M.run(x, U, P, H_STEP, 2, Y, dec)
    assert str(err.value) == message


@pytest.mark.parametrize('what', ['X', 'U', 'P', 'rows'])
def test_run_batch_rejects_wrong_shapes(what):
    x, u, P = _arrays()
    X, U, PP = np.tile(x, (3, 1)), np.tile(u, (3, 1)), np.tile(P, (3, 1))
    if what == 'X':
        X = X[:, :5].copy()
    elif what == 'U':
        U = U[:, :3].copy()
    elif what == 'P':
        PP = PP[:, :10].copy()
    else:
        U = U[:2].copy()                      # fewer input rows than vehicles
    with pytest.raises(ValueError) as err:
        M.run_batch(X, U, PP, H_STEP, 2)
    assert str(err.value) == 'model.run_batch: X, U, P must be (N, NX), (N, NU), (N, NP)'


@pytest.mark.parametrize('kernel, message', [
    ('step', STATE), ('outputs', 'model.outputs: output vector must have NY entries'),
    ('derivatives', INPUT)])
def test_single_kernels_reject_short_arrays(kernel, message):
    x, u, P = _arrays()
    with pytest.raises(ValueError) as err:
        if kernel == 'step':
            M.step(x[:5].copy(), u, P, H_STEP)
        elif kernel == 'outputs':
            M.outputs(x, u, P, np.zeros(3))
        else:
            M.derivatives(x, u[:3].copy(), P, np.zeros(M.NX))
    assert str(err.value) == message


# --------------------------------------------------------------------------------------------
# run_batch_outputs: the recording batch: per car the outputs of a single model.run
# with outputs every `decimation` steps and its inputs per step, bit for bit
# --------------------------------------------------------------------------------------------
def _commands(n_steps):
    """A steering-wheel angle profile shared by all cars: zero, a ramp over 7 steps, a hold,
    a step back; and a driver torque that steps twice (it drives the torque-mode cars)."""
    k = np.arange(n_steps)
    sw = np.clip((k - 40) / 7.0, 0.0, 1.0) * 0.05 - 0.08 * (k >= 600)
    torque = 0.8 * (k >= 100) - 2.0 * (k >= 450)
    return np.column_stack([sw, torque])


def _single_recorded(p, x0, u, n_steps, decimation, commands=None):
    """One car through model.run with one input row per step (the commands replacing its
    steering-wheel angle and torque), outputs every `decimation` steps."""
    U = np.tile(u, (n_steps, 1))
    if commands is not None:
        U[:, M.U_SW_ANGLE], U[:, M.U_SW_TORQUE] = commands[:, 0], commands[:, 1]
    x = x0.copy()
    Y = np.full((n_steps // decimation, M.NY), np.nan)
    rows = M.run(x, U, M.pack(p), H_STEP, n_steps, Y, decimation)
    assert rows == n_steps // decimation
    return x, Y


def _recorded_batch(items, n_steps, decimation, outputs, commands=None, rows=None):
    X = np.array([x for _, x, _ in items])
    U = np.array([u for _, _, u in items])
    P = np.array([M.pack(p) for p, _, _ in items])
    U0 = U.copy()
    outputs = np.asarray(outputs, dtype=np.int64)
    rows = n_steps // decimation if rows is None else rows
    Y = np.full((len(items), rows, len(outputs)), np.nan)
    if commands is None:
        commanded, commands = np.zeros(0, np.int64), np.zeros((0, 0))
    else:
        commanded = np.array([M.U_SW_ANGLE, M.U_SW_TORQUE], np.int64)
    written = M.run_batch_outputs(X, U, P, H_STEP, n_steps, Y, decimation, outputs, commands,
                                  commanded)
    np.testing.assert_array_equal(U, U0)                  # U is not changed
    return X, Y, written


@pytest.mark.parametrize('decimation', [1, 7, 10])
def test_recording_batch_equals_single_runs_outputs_bit_for_bit(decimation):
    """Every car of the spread (every level, both modes, a diverging car), all NY outputs, with
    a shared command profile: each car's rows and final state equal its single run's."""
    items = variants()
    n = 800
    commands = _commands(n)
    X, Y, written = _recorded_batch(items, n, decimation, np.arange(M.NY), commands)
    assert written == n // decimation
    for j, (p, x0, u) in enumerate(items):
        x, Ys = _single_recorded(p, x0, u, n, decimation, commands)
        np.testing.assert_array_equal(X[j], x, err_msg=f'vehicle {j}')
        np.testing.assert_array_equal(Y[j], Ys, err_msg=f'vehicle {j}')
    # not trivial: the series move, and the commands reached the cars
    assert len(np.unique(Y[:, -1, M.Y_YAW_RATE])) == len(items)
    j_angle = next(j for j, (_, _, u) in enumerate(items) if u[M.U_MODE] == M.MODE_ANGLE)
    assert Y[j_angle, -1, M.Y_SW_ANGLE] == commands[-1, 0]


def test_recording_batch_without_commands_equals_run_batch():
    """Constant inputs (no commands): the final states are run_batch's, bit for bit, and the
    rows those of single runs (a diverging car's too); a selection of outputs is those columns
    of the full record."""
    items = variants()
    n = 3000
    X_plain = _batch(items, n)
    assert X_plain[-1, M.X_DIVERGED] == 1.0               # the oversteering car (state held)
    sel = [M.Y_STATUS, M.Y_YAW_RATE, M.Y_SW_TORQUE, M.Y_YAW_RATE]
    X, Y, written = _recorded_batch(items, n, 10, sel)
    np.testing.assert_array_equal(X, X_plain)
    _, Y_all, _ = _recorded_batch(items, n, 10, np.arange(M.NY))
    np.testing.assert_array_equal(Y, Y_all[:, :, sel])
    for j, (p, x0, u) in enumerate(items):
        np.testing.assert_array_equal(Y_all[j], _single_recorded(p, x0, u, n, 10)[1])


def test_recording_batch_of_state_outputs_equals_single_runs():
    """Outputs that are states (the kernel copies them from its lanes, computing the others):
    the same rows as the single runs, an analytic car in torque mode (its steering-wheel angle
    and rate are computed, 5.26) included."""
    items = variants()
    p = items[0][0].replace(**{'steering.model': 'analytic'})
    items.append((p, M.initial_state(p, 25.0), M.inputs(M.MODE_TORQUE, speed=25.0)))
    n = 500
    commands = _commands(n)
    sel = [M.Y_SW_ANGLE, M.Y_YAW_RATE, M.Y_SW_RATE, M.Y_POS_Y, M.Y_SIDESLIP]
    X, Y, _ = _recorded_batch(items, n, 10, sel, commands)
    for j, (p, x0, u) in enumerate(items):
        x, Ys = _single_recorded(p, x0, u, n, 10, commands)
        np.testing.assert_array_equal(X[j], x, err_msg=f'vehicle {j}')
        np.testing.assert_array_equal(Y[j], Ys[:, sel], err_msg=f'vehicle {j}')
    # the torque-mode analytic car's wheel rate is computed, not its state (held at 0)
    assert X[-1, M.X_SW_RATE] == 0.0 and Y[-1, -1, 2] != 0.0


def test_recording_batch_of_many_cars_in_blocks():
    """More cars than a block, an odd count, mixed levels: spot checks equal their single
    runs; fewer rows than samples: the first rows only, like run."""
    rng = np.random.default_rng(7)
    base = H.load('complex.yaml')
    items = []
    for k in range(2 * M.BLOCK + 5):
        p = base.replace(**{'steering.model': ('analytic', 'simple', 'complex')[k % 3],
                            'vehicle.mass': float(rng.uniform(1000, 2500))})
        v = float(rng.uniform(5, 45))
        items.append((p, M.initial_state(p, v), M.inputs(M.MODE_ANGLE, speed=v)))
    n = 300
    commands = _commands(n)
    X, Y, written = _recorded_batch(items, n, 10, [M.Y_YAW_RATE, M.Y_LAT_ACC], commands,
                                    rows=12)
    assert written == 12 and Y.shape[1] == 12
    for j in range(0, len(items), 9):
        p, x0, u = items[j]
        x, Ys = _single_recorded(p, x0, u, n, 10, commands)
        np.testing.assert_array_equal(X[j], x, err_msg=f'vehicle {j}')
        np.testing.assert_array_equal(Y[j], Ys[:12][:, [M.Y_YAW_RATE, M.Y_LAT_ACC]],
                                      err_msg=f'vehicle {j}')


@pytest.mark.parametrize('what', ['Y', 'decimation', 'outputs', 'commands', 'commanded'])
def test_recording_batch_rejects_wrong_shapes(what):
    x, u, P = _arrays()
    X, U, PP = np.tile(x, (3, 1)), np.tile(u, (3, 1)), np.tile(P, (3, 1))
    Y, dec, outs = np.zeros((3, 2, 2)), 1, np.array([0, 1], np.int64)
    cmds, cmd = np.zeros((2, 1)), np.array([M.U_SW_ANGLE], np.int64)
    if what == 'Y':
        Y = np.zeros((2, 2, 2))
    elif what == 'decimation':
        dec = 0
    elif what == 'outputs':
        outs = np.array([0, M.NY], np.int64)
    elif what == 'commands':
        cmds = np.zeros((1, 1))                   # fewer rows than steps
    else:
        cmd = np.array([M.NU], np.int64)
    with pytest.raises(ValueError):
        M.run_batch_outputs(X, U, PP, H_STEP, 2, Y, dec, outs, cmds, cmd)
