"""Parameters of vehicle_sim: typed, documented, validated, loaded from ROS 2 params files.

Every parameter has one entry in ``SCHEMA``: its dotted name (the ROS parameter name), type,
default, allowed range, unit, symbol, the chapter equation it enters and a one-line meaning.
The README's parameter table is generated from it (``python -m vehicle_sim.params --markdown``).

Files use the ROS 2 params-file layout::

    vehicle_sim:            # or /** for any node
      ros__parameters:
        vehicle:
          mass: 1700.0
        steering.ratio: 16.0   # dotted keys work too

Conventions: SI units, radians, ISO 8855 axes (x forward, y left, z up). Cornering stiffnesses
are per axle (both tyres added), N/rad.  Equation numbers refer to Pfeffer & Braess,
"Basics of Lateral Vehicle Dynamics", Steering Handbook ch. 5 (see shared/PHYSICS.md).
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Mapping

import yaml

from ..constants import KMH, MAX_DEAD_TIME_STEPS
from ..topics import COMMAND_TOPICS
from .longitudinal import longitudinal_specs
from .relations import check_integrator_stability, check_relations, check_value  # noqa: F401
from .spec import INF, MAX_CURVE_POINTS, ParameterError, Spec, _f, _torque_actuator  # noqa: F401
from .tyre_specs import magic_formula_specs

STEERING_MODELS = ('analytic', 'simple', 'complex')
TYRE_MODELS = ('linear', 'magic_formula', 'load_linear')
TIMEOUT_ACTIONS = ('hold', 'release')
RECORD_FAILURE_ACTIONS = ('exit', 'continue')
BAG_COMPRESSIONS = ('zstd', 'lz4', 'none')
WHOLE_NUMBERS = ('bag_compression_level',)      # number parameters that must be integers
SYNC_MODES = ('realtime', 'free', 'lockstep')
# the command topics lockstep can wait for: every command topic the Session takes
LOCKSTEP_TOPICS = tuple(COMMAND_TOPICS)
ASSIST_SOURCES = ('internal', 'external')
STEERING_SYSTEMS = ('mechanical', 'steer_by_wire')
EPS_TYPES = ('column', 'rack')
DRIVER_MODELS = ('hands_off', 'hands_on')
# the node's ROS interface (docs/autoware.md): its own topics only, or Autoware's beside them
INTERFACE_PROFILES = ('native', 'autoware')

# Upper bounds are plausibility limits, deliberately wide (a 100 t vehicle, a 20 m wheelbase, ten
# times the stiffest tyre or steering part in use): they catch typos and unit slips (1e30 kg, a
# wheelbase in mm), not unusual cars.
# A default of None marks a required parameter: every params file must give the car's mass,
# inertia, geometry, cornering stiffnesses and steering ratio, compliances and trails.
SCHEMA: tuple[Spec, ...] = (
    # --- vehicle body (5.11-5.13) ---
    _f('vehicle.mass', None, 'kg', 'm', '5.11-5.13', 'vehicle mass', 0.0, 1e5, True),
    _f('vehicle.yaw_inertia', None, 'kg m^2', 'Iz', '5.13', 'yaw moment of inertia about the CG',
       0.0, 1e6, True),
    _f('vehicle.cg_to_front_axle', None, 'm', 'lF', '5.8, 5.13', 'CG to front axle distance',
       0.0, 10.0, True),
    _f('vehicle.cg_to_rear_axle', None, 'm', 'lR', '5.9, 5.13', 'CG to rear axle distance',
       0.0, 10.0, True),
    _f('vehicle.kinematic_speed', 2.0, 'm/s', 'v_kin', 'low-speed blend',
       'below v_kin/2 the lateral states follow the kinematic single-track model, above v_kin the '
       'dynamic one; linear blend in between (the 1/v terms of 5.8/5.9 are singular at standstill)',
       0.0, 20.0, True),
    _f('vehicle.speed_time_constant', 2.0, 's', 'tau_v', '5.11',
       'the speed follows speed_cmd as dv/dt = (v_cmd - v)/tau_v, limited to +-a_max: the net '
       'longitudinal force of 5.11 (drive, brake and drag together); not while coasting '
       '(coast_cmd)', 0.0, 1000.0, True),
    _f('vehicle.max_longitudinal_acceleration', 4.0, 'm/s^2', 'a_max', '5.11',
       'limit of the drive/brake force divided by the mass', 0.0, 50.0, True),
    # coasting (coast_cmd, throttle released): no drive force in 5.11, the car slows by these
    _f('vehicle.rolling_resistance', 0.012, '-', 'f_R', '5.11',
       'rolling resistance coefficient: a force f_R m g against the rolling wheels while '
       'coasting; 0.012 is a passenger-car tyre on dry asphalt (0.010-0.015)', 0.0, 0.1),
    _f('vehicle.drag_area', 0.7, 'm^2', 'c_w A', '5.11',
       'aerodynamic drag coefficient times frontal area: a force 1/2 rho c_w A v^2 against the '
       'motion while coasting; 0.7 m^2 is a mid-size saloon (c_w 0.30, A 2.3 m^2)', 0.0, 20.0),
    _f('vehicle.air_density', 1.225, 'kg/m^3', 'rho', '5.11',
       'air density for the drag (ISO 2533 standard atmosphere at sea level, 15 deg C)',
       0.0, 5.0),
    *longitudinal_specs(),
    # --- vehicle body outline (standard tests: ISO 3888 cone layout and gate checks) ---
    _f('vehicle.width', 1.8, 'm', 'w', 'ISO 3888',
       'overall body width (without mirrors): sets the ISO 3888 lane widths and the body corners '
       'checked against the cones; 1.8 m is a mid-size car (1.7-1.9 m)', 0.5, 3.0),
    _f('vehicle.length', 4.7, 'm', 'L_body', 'ISO 3888',
       'overall body length, centred on the wheelbase midpoint (equal overhangs): the body '
       'corners checked against the cones; 4.7 m is a mid-size car (4.4-5.0 m)', 1.0, 12.0),
    # --- tyres (5.4) ---
    _f('tyres.cornering_stiffness_front', None, 'N/rad', 'CaF', '5.4, 5.28',
       'front axle cornering stiffness (both tyres)', 0.0, 2e6, True),
    _f('tyres.cornering_stiffness_rear', None, 'N/rad', 'CaR', '5.4',
       'rear axle cornering stiffness (both tyres); no rear compliance, so CaR,eff = CaR',
       0.0, 2e6, True),
    _f('tyres.relaxation_length', 0.0, 'm', 'sigma', 'tyre lag',
       'first-order tyre lag dF/dt = v/sigma (C*alpha - F) on both axles; 0 switches it off, '
       'otherwise >= 0.05 m (RK4 stability at 1 kHz up to 100 m/s)', 0.0, 10.0),
    # --- nonlinear tyres, load transfer, road (vehicle_sim/tyres.py, docs/tyres.md) ---
    Spec('tyres.model', str, 'linear', '-', '', '5.4 / MF 5.2',
         'tyre model: linear (5.4, CaF/CaR), magic_formula (MF 5.2 pure lateral slip and '
         'pneumatic trail, two tyres per axle, load transfer, road.friction), load_linear '
         "(CommonRoad's tyre: stiffness and force proportional to the load, no load transfer, no "
         'trail); the nonlinear ones need steering.model simple or complex',
         choices=TYRE_MODELS),
    Spec('tyres.magic_formula.match_linear', bool, True, '-', '', 'LKY, LTR',
         'scale the MF cornering stiffness (LKY per axle) and trail (LTR) so that at small slip '
         'the car equals its linear configuration (CaF, CaR, steering.pneumatic_trail)'),
    *magic_formula_specs(),
    _f('road.friction', 1.0, '-', 'mu', 'LMUY',
       'road friction relative to the tyre data: scales the peak force and divides the trail '
       'slope Bt (magic_formula, load_linear; no effect on linear tyres); settable at run time '
       'and by road_friction_cmd', 0.01, 2.0),
    _f('vehicle.cg_height', 0.55, 'm', 'h', 'load transfer',
       'CG height above ground (longitudinal m*ax*h/l and lateral load transfer)', 0.0, 5.0),
    _f('vehicle.track_front', 1.55, 'm', 't_F', 'load transfer', 'front track width',
       0.0, 5.0, True),
    _f('vehicle.track_rear', 1.55, 'm', 't_R', 'load transfer', 'rear track width',
       0.0, 5.0, True),
    _f('vehicle.load_transfer_share_front', 0.55, '-', 'lambda_F', 'load transfer',
       "front axle's share of the lateral load transfer moment m*ay*h (the front roll-stiffness "
       'share for roll centres at the ground): dFz_F = lambda_F m ay h / t_F', 0.0, 1.0),
    _f('vehicle.load_transfer_time_constant', 0.1, 's', 'tau_LT', 'load transfer',
       'first-order lag of the accelerations that transfer load (body roll and pitch)',
       0.01, 10.0),
    _f('vehicle.lift_front', 0.0, 'N/(m/s)^2', 'c_zF', 'Sect. 5.3',
       'aerodynamic lift on the front axle per speed squared (1/2 rho c_zF A); < 0 downforce',
       -100.0, 100.0),
    _f('vehicle.lift_rear', 0.0, 'N/(m/s)^2', 'c_zR', 'Sect. 5.3',
       'aerodynamic lift on the rear axle per speed squared (1/2 rho c_zR A); < 0 downforce',
       -100.0, 100.0),
    # --- steering system (5.17-5.28) ---
    Spec('steering.model', str, 'analytic', '-', '', 'Table 5.2',
         'steering model level: analytic (quasi-static compliance, exactly the closed forms), '
         'simple (+ steering-wheel and rack inertia and damping), complex (+ column and rack '
         'friction with pre-sliding, boost curve)', choices=STEERING_MODELS),
    _f('steering.ratio', None, '-', 'iS', '5.17, 5.20', 'kinematic steering ratio dH/d',
       0.0, 100.0, True),
    _f('steering.torsion_bar_stiffness', None, 'N m/rad', 'CT', '5.23, 5.27',
       'torsional stiffness between steering wheel and pinion (torsion bar and column)',
       0.0, 1e5, True),
    _f('steering.axle_stiffness', None, 'N m/rad', 'CR', '5.24, 5.27',
       'torsional stiffness of tie rods and wheel mounting about the steering axes',
       0.0, 1e7, True),
    _f('steering.assist_ratio', 1.0, '-', 'AS', '5.22, 5.27',
       'power-assist ratio: rack torque / (iS * torsion-bar torque); 1 = no assist', 1.0, 100.0),
    _f('steering.caster_trail', None, 'm', 'r_tau', '5.21', 'constructive caster trail',
       0.0, 0.2),
    _f('steering.pneumatic_trail', None, 'm', 'rP', '5.21', 'pneumatic trail of the front tyres',
       0.0, 0.2),
    _f('steering.wheel_inertia', 0.045, 'kg m^2', 'JH', 'simple, complex',
       'steering wheel and upper column inertia', 0.0, 10.0, True),
    _f('steering.wheel_damping', 0.3, 'N m s/rad', 'dH', 'simple, complex',
       'viscous damping of the steering column', 0.0, 1e3),
    # JR and dR give the wheel-held steering mode 7.0 Hz with damping 0.83 at 80 km/h on the
    # Table 5.2 car (Mouri et al. 2007: 6-7 Hz, 0.8-0.9); JR is dominated by the assist motor's
    # inertia seen through its gear and iS^2.
    _f('steering.rack_inertia', 16.0, 'kg m^2', 'JR', 'simple, complex',
       'rack, road wheels about the steering axes and assist motor, referred to the road-wheel '
       'steer angle', 0.0, 1e4, True),
    _f('steering.rack_damping', 1100.0, 'N m s/rad', 'dR', 'simple, complex',
       'viscous damping of rack and road wheels, referred to the road-wheel steer angle', 0.0, 1e6),
    _f('steering.column_friction', 0.3, 'N m', 'Fc_H', 'complex',
       'Coulomb friction level of the steering column (at the steering wheel)', 0.0, 100.0),
    _f('steering.column_presliding_angle', 0.004, 'rad', 'z_H', 'complex',
       'steering-wheel deflection at which column friction is fully developed (pre-sliding)',
       0.0, 1.0, True),
    _f('steering.rack_friction', 25.0, 'N m', 'Fc_R', 'complex',
       'Coulomb friction level of the rack, as a torque about the steering axes', 0.0, 1e4),
    _f('steering.rack_presliding_angle', 0.0005, 'rad', 'z_R', 'complex',
       'road-wheel deflection at which rack friction is fully developed (pre-sliding)',
       0.0, 1.0, True),
    _f('steering.presliding_damping_ratio', 0.7, '-', 'zeta_f', 'complex',
       'damping ratio of the friction elements in pre-sliding (sets the LuGre sigma1)', 0.0, 10.0),
    Spec('steering.boost_torque', list, [], 'N m', 'MT_i', 'complex',
         'boost curve: torsion-bar torques (ascending, >= 0); empty = linear assist AS'),
    Spec('steering.boost_assist', list, [], 'N m', 'MA_i', 'complex',
         'boost curve: assist torque at the pinion for each boost_torque (odd-symmetric)'),
    Spec('steering.boost_speed', list, [], 'm/s', 'v_i', 'complex',
         'boost speed points (ascending); empty = no speed dependence'),
    Spec('steering.boost_speed_factor', list, [], '-', 'f_i', 'complex',
         'factor on the assist torque at each boost_speed'),
    _f('steering.max_wheel_angle', 9.0, 'rad', 'dH_max', 'steering lock',
       'steering lock: the rack end stop, as a steering-wheel angle (9 rad = 1.43 turns, a '
       'road-wheel angle of dH_max/iS); larger angle commands saturate at it', 0.0, 50.0, True),
    _f('steering.max_wheel_rate', 0.0, 'rad/s', 'dH_rate_max', 'input limit',
       'angle mode: the steering wheel moves toward the command at most this fast, as a '
       "steering robot's actuator does (typically 15-25 rad/s); 0 = no limit, the ideal step "
       'the closed forms and the step-response KPIs assume', 0.0, 1000.0),
    _f('steering.max_wheel_torque', 40.0, 'N m', 'MH_max', 'input limit',
       'steering-wheel torque command limit; larger commands saturate at it', 0.0, 1000.0, True),
    # --- steering: EPS motor, hands-on driver (docs/steering_interfaces.md) ---
    Spec('steering.assist_source', str, 'internal', '-', '', 'Sect. 5.3',
         'internal: the model\'s assist (AS or the boost curve) acts; external: it is off and '
         'only eps_motor_torque_cmd assists (a user\'s assist law); simple and complex levels',
         choices=ASSIST_SOURCES),
    Spec('steering.eps_type', str, 'column', '-', '', 'Sect. 5.3',
         'where the EPS motor acts: column (on the pinion side of the torsion bar, through '
         'eps_ratio) or rack (on the rack, through eps_ratio and rack_travel_ratio)',
         choices=EPS_TYPES),
    _f('steering.eps_ratio', 18.0, '-', 'i_M', 'Sect. 5.3',
       'EPS gear: column type, column torque per motor torque (N m/N m, a worm gear); rack '
       'type, rack force per motor torque (N/(N m) = rad/m, ball screw and belt)', 0.0, 1e5,
       True),
    *_torque_actuator('steering.eps', 'EPS motor (at the motor)', 'M', 6.0),
    _f('steering.rack_travel_ratio', 0.12, 'm/rad', 'c_R', 'Sect. 5.3',
       'rack travel per road-wheel steer angle (the steering arm): the rack outputs in m and N '
       'and the rack-type EPS gear use it', 0.0, 1.0, True),
    Spec('steering.driver_model', str, 'hands_off', '-', '', 'Fig. 5.17',
         'torque mode: hands_off = the torque command alone drives the wheel (0 = free '
         'control); hands_on = a driver\'s arms hold driver_target_angle with '
         'driver_arm_stiffness/damping/inertia, the torque command adds to them; simple and '
         'complex levels', choices=DRIVER_MODELS),
    _f('steering.driver_arm_inertia', 0.05, 'kg m^2', 'J_d', 'hands-on driver',
       "the driver's arms' inertia about the steering-wheel axis (adds to wheel_inertia)",
       0.0, 1.0),
    _f('steering.driver_arm_stiffness', 10.0, 'N m/rad', 'k_d', 'hands-on driver',
       "the driver's arms' stiffness about the target angle", 0.0, 1000.0),
    _f('steering.driver_arm_damping', 1.0, 'N m s/rad', 'd_d', 'hands-on driver',
       "the driver's arms' damping", 0.0, 50.0),
    _f('steering.driver_target_angle', 0.0, 'rad', 'dH_d', 'hands-on driver',
       'the steering-wheel angle the hands-on driver holds', -50.0, 50.0),
    # --- steering: steer-by-wire (vehicle_sim/steering/steer_by_wire.py) ---
    Spec('steering.system', str, 'mechanical', '-', '', 'Sect. 5.3',
         'mechanical: steering wheel and rack coupled by the torsion bar; steer_by_wire: '
         'decoupled, the rack follows road_wheel_angle_cmd through the rack actuator and the '
         'wheel feels feedback_torque_cmd only; simple and complex levels',
         choices=STEERING_SYSTEMS),
    _f('steering.rack_actuator_bandwidth', 10.0, 'Hz', 'f_act', 'steer-by-wire',
       'natural frequency of the rack position loop (second order)', 0.0, 50.0, True),
    _f('steering.rack_actuator_damping_ratio', 1.0, '-', 'zeta_act', 'steer-by-wire',
       'damping ratio of the rack position loop (1 = critically damped)', 0.1, 2.0),
    _f('steering.rack_actuator_max_force', 20000.0, 'N', 'F_act,max', 'steer-by-wire',
       'rack actuator force limit (at the rack; rack_travel_ratio refers it to the steering '
       'axes)', 0.0, 1e6, True),
    _f('steering.rack_actuator_max_rate', 0.0, 'rad/s', 'd_ref,rate', 'steer-by-wire',
       'rate limit of the road-wheel angle reference; 0 = no limit', 0.0, 100.0),
    _f('steering.rack_actuator_dead_time_steps', 0.0, 'steps', 'n_act', 'steer-by-wire',
       'rack actuator dead time in whole physics steps (0..16)', 0.0, MAX_DEAD_TIME_STEPS),
    *_torque_actuator('steering.feedback', 'hand-wheel feedback actuator (at the wheel)', 'fb',
                      15.0),
    # --- simulation ---
    _f('simulation.physics_rate_hz', 1000.0, 'Hz', '1/h', 'integrator',
       'fixed integration rate (RK4, inputs held over each step)', 10.0, 100000.0),
    _f('simulation.initial_speed', 80.0 * KMH, 'm/s', 'v0', '5.11',
       'speed at start and after reset; speed_cmd starts here too', 0.0, 100.0),
    # --- simulation: stepping against controllers (docs/testing.md) ---
    Spec('simulation.sync', str, 'realtime', '-', '', 'stepping',
         'realtime: paced by real_time_factor; free: as fast as possible (= realtime with '
         'real_time_factor 0); lockstep: each control period waits for one message on every '
         'simulation.lockstep_topics topic', choices=SYNC_MODES),
    Spec('simulation.lockstep_topics', tuple, ('steering_wheel_angle_cmd',), '-', '', 'stepping',
         'lockstep: the command topics (relative names) that must each answer every control '
         'period', choices=LOCKSTEP_TOPICS),
    _f('simulation.control_rate_hz', 0.0, 'Hz', '', 'stepping',
       'lockstep: the control period the node waits on; 0 = publish_rate_hz (must divide it)',
       0.0, 10000.0),
    _f('simulation.lockstep_timeout', 2.0, 's', '', 'stepping',
       'lockstep: wall time to wait for the answers of one period before stepping on without '
       'them (reported on /diagnostics)', 0.0, 3600.0, True),
    # --- reference path for path-following controllers (vehicle_sim/reference_path.py)
    Spec('reference_path.points', list, [], 'm', 'x_i, y_i', 'lateral errors',
         'path points in the odom frame as one list x0, y0, x1, y1, ... (one parameter, so '
         '`ros2 param set` changes it at once); a closed path repeats its first point; '
         'empty = none (or the reference_path topic)'),
    Spec('reference_path.file', str, '', '-', '', 'lateral errors',
         'CSV file of path points x, y (m); overrides reference_path.points'),
    Spec('reference_path.cones_file', str, '', '-', '', 'live view',
         'CSV file of cone positions x, y (m), drawn in vehicle_markers (ns cones); '
         '`vehicle_sim_test layout iso3888-2 --params CAR` writes the ISO 3888 cones and path'),
    _f('reference_path.preview_distance', 10.0, 'm', 'L_p', 'lateral errors',
       'arc length ahead of the nearest path point for path_curvature_preview', 0.0, INF),
    # --- node (ROS adapter only) ---
    _f('publish_rate_hz', 100.0, 'Hz', '', 'node', 'output publishing rate (in simulation time)',
       0.1, 10000.0),
    _f('real_time_factor', 1.0, '-', '', 'node',
       'simulation speed over wall clock; 0 runs as fast as possible', 0.0, 1000.0),
    Spec('publish_clock', bool, True, '-', '', 'node',
         'publish /clock in simulation time; when not given, the node does so only in the root '
         'namespace (one clock owner: a car started with -r __ns:=/car2 publishes /clock only '
         'with -p publish_clock:=true)'),
    _f('command_timeout', 0.5, 's', '', 'node',
       'commands older than this trigger timeout_action; 0 never times out', 0.0, INF),
    Spec('angle_command_interpolation', bool, False, '-', '', 'node',
         'angle mode: ramp each steering-wheel angle command linearly from the applied angle over '
         'the interval since the previous one (at most 0.1 s), so a controller-rate stream '
         'drives the wheel at a steady rate, one command period later; false = each command is '
         'applied at its step boundary (reached within one physics step)'),
    Spec('timeout_action', str, 'hold', '-', '', 'node',
         'on command timeout: hold the last command, or release the wheel (free control)',
         choices=TIMEOUT_ACTIONS),
    Spec('frame_id', str, 'odom', '-', '', 'node', 'odometry parent frame'),
    Spec('child_frame_id', str, 'base_link', '-', '', 'node', 'vehicle frame (at the CG)'),
    Spec('record', bool, False, '-', '', 'recorder', 'record inputs and outputs to an MCAP bag'),
    Spec('record_dir', str, 'bags', '-', '', 'recorder', 'directory for recorded bags'),
    Spec('bag_name', str, '', '-', '', 'recorder', 'bag name; empty = vehicle_sim_<timestamp>'),
    Spec('record_failure_action', str, 'exit', '-', '', 'recorder',
         'when record is true and the bag cannot be created at start-up (unwritable record_dir, '
         'bag_name naming an existing bag): exit (code 2, one-line error) or continue without a '
         'bag (ERROR in the log and /diagnostics); a failure later always continues without it',
         choices=RECORD_FAILURE_ACTIONS),
    _f('bag_split_size', 0.0, 'B', '', 'recorder', 'split bag files at this size; 0 = never',
       0.0, INF),
    _f('bag_split_duration', 0.0, 's', '', 'recorder',
       'split bag files after this simulated duration; 0 = never', 0.0, INF),
    _f('bag_chunk_duration', 1.0, 's', '', 'recorder',
       'longest wall-clock time data waits in memory before its chunk is written (what SIGKILL '
       'can lose)', 0.01, 60.0),
    Spec('bag_compression', str, 'zstd', '-', '', 'recorder',
         'chunk compression of the bag (zstd, lz4 or none); runs on the recorder\'s writer thread',
         choices=BAG_COMPRESSIONS),
    _f('bag_compression_level', 1.0, '-', '', 'recorder',
       'zstd level of the chunk compression (a whole number; lz4 and none ignore it)', 1.0, 19.0),
    _f('bag_chunk_size', 1048576.0, 'B', '', 'recorder',
       'uncompressed bytes after which a chunk is written even before bag_chunk_duration',
       1024.0, 1073741824.0),
    # --- the node's ROS interface (ROS adapter only, not physics; docs/autoware.md) ---
    Spec('interface.profile', str, 'native', '-', '', 'node',
         "native: the node's own topics; autoware: also simple_planning_simulator's interface "
         '(Control in, steering/velocity/gear/control-mode reports, /localization/kinematic_state '
         'and acceleration out), the tyre angle reaching the road wheels through the steering '
         'actuator of steering.system (docs/autoware.md); set at startup only',
         choices=INTERFACE_PROFILES),
    # --- live view and real-time scheduling (ROS adapter only, not physics) ---
    _f('foxglove.port', 0.0, '-', '', 'live view',
       'Foxglove WebSocket server port (a whole number); 0 = no server', 0.0, 65535.0),
    Spec('foxglove.host', str, '127.0.0.1', '-', '', 'live view',
         'address the Foxglove WebSocket server binds to (0.0.0.0: every interface)'),
    _f('simulation.realtime_priority', 0.0, '-', '', 'node',
       'SCHED_FIFO priority (1-99, a whole number) of the node threads (pacing, executor, DDS), '
       'memory locked; '
       '0 = normal scheduling. Where not permitted: a warning and normal scheduling', 0.0, 99.0),
)

SPECS: dict[str, Spec] = {s.name: s for s in SCHEMA}
MODEL_GROUPS = ('vehicle', 'tyres', 'steering', 'simulation', 'road')
GROUPS = MODEL_GROUPS + ('reference_path', 'foxglove', 'interface')


def _attr(name: str) -> str:
    # tyres.magic_formula.pcy1 -> magic_formula_pcy1
    return name.split('.', 1)[1].replace('.', '_') if '.' in name else name


def _group_class(group: str, doc: str):
    fields = [(_attr(s.name), Any, dataclasses.field(default=s.default if s.kind is not list
                                                      else tuple(s.default)))
              for s in SCHEMA if s.name.split('.')[0] == group and '.' in s.name]
    return dataclasses.make_dataclass(group.capitalize() + 'Params', fields, frozen=True,
                                      namespace={'__doc__': doc})


VehicleParams = _group_class('vehicle', 'Vehicle body (SI units).')
TyreParams = _group_class('tyres', 'Axle tyre characteristics (per axle).')
SteeringParams = _group_class('steering', 'Steering system (5.17-5.28) and its dynamic levels.')
SimulationParams = _group_class('simulation', 'Integrator and initial state.')
RoadParams = _group_class('road', 'Road surface (friction).')
FoxgloveParams = _group_class('foxglove', 'Foxglove live view (vehicle_sim.ros.live).')
InterfaceParams = _group_class('interface', "The node's ROS interface profile (docs/autoware.md).")
ReferencePathParams = _group_class('reference_path', 'Reference path for lateral errors.')
NodeParams = dataclasses.make_dataclass(
    'NodeParams',
    [(s.name, Any, dataclasses.field(default=s.default)) for s in SCHEMA if '.' not in s.name],
    frozen=True, namespace={'__doc__': 'ROS node and recorder settings (not physics).'})


@dataclass(frozen=True)
class Params:
    """The full, validated parameter set."""
    vehicle: Any = dataclasses.field(default_factory=VehicleParams)
    tyres: Any = dataclasses.field(default_factory=TyreParams)
    steering: Any = dataclasses.field(default_factory=SteeringParams)
    simulation: Any = dataclasses.field(default_factory=SimulationParams)
    road: Any = dataclasses.field(default_factory=RoadParams)
    node: Any = dataclasses.field(default_factory=NodeParams)
    foxglove: Any = dataclasses.field(default_factory=FoxgloveParams)
    reference_path: Any = dataclasses.field(default_factory=ReferencePathParams)
    interface: Any = dataclasses.field(default_factory=InterfaceParams)

    @property
    def wheelbase(self) -> float:
        return self.vehicle.cg_to_front_axle + self.vehicle.cg_to_rear_axle

    def to_flat(self) -> dict[str, Any]:
        """Dotted name -> value, for every parameter (the ROS parameter view)."""
        out = {}
        for s in SCHEMA:
            value = getattr(self._group(s.name), _attr(s.name))
            out[s.name] = list(value) if s.kind in (list, tuple) else value
        return out

    def _group(self, name: str):
        return getattr(self, name.split('.')[0]) if '.' in name else self.node

    def replace(self, **flat: Any) -> 'Params':
        """A copy with some dotted-name values changed, validated like a file."""
        merged = self.to_flat()
        merged.update(flat)
        return from_flat(merged, source='replace()')


def from_flat(flat: Mapping[str, Any], source: str = 'parameters',
              changed: tuple[str, ...] = ()) -> Params:
    """Build Params from dotted names; missing names take their defaults. changed: the names
    the caller just set (a rejection for a relation names one of them)."""
    return from_checked(checked_values(flat, source), source, changed)


def checked_values(flat: Mapping[str, Any], source: str = 'parameters') -> dict[str, Any]:
    """Every parameter's checked value by dotted name: flat's (each through check_value), the
    defaults for the others. Lists become tuples. Relations between values are not checked yet
    (from_checked does), so a caller that varies a few values checks the rest once."""
    values = dict(_DEFAULTS)
    for name, value in flat.items():
        value = check_value(name, value, source)
        values[name] = tuple(value) if isinstance(value, list) else value
    for name, value in values.items():
        if value is None:
            raise ParameterError(f"{source}: required parameter '{name}' is missing")
    return values


def from_checked(values: Mapping[str, Any], source: str = 'parameters',
                 changed: tuple[str, ...] = ()) -> Params:
    """Params from checked_values' dict (every name, each value checked alone): checks the
    relations between them and the integrator's stability, then builds the groups."""
    check_relations(values, source)
    check_integrator_stability(values, source, changed)
    groups: dict[str, dict[str, Any]] = {g: {} for g in GROUPS}
    node = {}
    for name, group, attr in _FIELDS:
        if group is None:
            node[attr] = values[name]
        else:
            groups[group][attr] = values[name]
    return Params(vehicle=VehicleParams(**groups['vehicle']), tyres=TyreParams(**groups['tyres']),
                  steering=SteeringParams(**groups['steering']),
                  simulation=SimulationParams(**groups['simulation']),
                  road=RoadParams(**groups['road']), node=NodeParams(**node),
                  foxglove=FoxgloveParams(**groups['foxglove']),
                  reference_path=ReferencePathParams(**groups['reference_path']),
                  interface=InterfaceParams(**groups['interface']))


# every parameter's default (lists as tuples) and where from_checked puts it: (name, group or
# None for the node's own, attribute)
_DEFAULTS = {s.name: (tuple(s.default) if s.kind is list else s.default) for s in SCHEMA}
_FIELDS = tuple((s.name, s.name.split('.', 1)[0] if '.' in s.name else None, _attr(s.name))
                for s in SCHEMA)


def _flatten(tree: Mapping[str, Any], prefix: str, out: dict[str, Any], source: str) -> None:
    for key, value in tree.items():
        if not isinstance(key, str):
            raise ParameterError(f'{source}: key {key!r} is not a string')
        name = prefix + key
        if isinstance(value, Mapping):
            _flatten(value, name + '.', out, source)
        else:
            if name in out:
                raise ParameterError(f"{source}: parameter '{name}' is given twice")
            out[name] = value


def section_applies(section: Any, node_name: str = 'vehicle_sim',
                    namespace: str | None = None) -> bool:
    """Whether a params-file section holds the node's parameters (docs/node.md, *Parameters*):
    its fully qualified name, '/**', '/**/<name>', or the bare node name, which (unlike rcl, which
    matches it only in the root namespace) applies under any namespace, so one file serves every
    `-r __ns:=/carN`. Sections for other namespaces do not apply; with `namespace` None (a file
    read offline, for no running node) the node's name under any namespace does."""
    name = str(section).lstrip('/')
    if name in (node_name, '**', '**/' + node_name):
        return True
    if namespace is None:
        return name.endswith('/' + node_name)
    return name == (namespace.rstrip('/') + '/' + node_name).lstrip('/')


def flat_from_yaml_text(text: str, source: str = 'params file',
                        node_name: str = 'vehicle_sim', namespace: str | None = None,
                        required: bool = True) -> dict[str, Any]:
    """Dotted name -> raw value from a ROS 2 params file: the sections that apply to the node
    (section_applies); `required`: a file without one is an error."""
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, 'problem_mark', None)
        where = f' at line {mark.line + 1}' if mark is not None else ''
        problem = getattr(exc, 'problem', None) or 'invalid YAML'
        raise ParameterError(f'{source}: not valid YAML{where}: {problem}') from None
    if not isinstance(doc, Mapping):
        raise ParameterError(f'{source}: expected a mapping with a "{node_name}:" or "/**:" '
                             'section holding "ros__parameters:"')
    flat: dict[str, Any] = {}
    found = False
    for section, body in doc.items():
        if not section_applies(section, node_name, namespace):
            continue
        if not isinstance(body, Mapping) or not isinstance(body.get('ros__parameters'), Mapping):
            raise ParameterError(f"{source}: section '{section}' has no 'ros__parameters' mapping")
        found = True
        _flatten(body['ros__parameters'], '', flat, source)
    if not found and required:
        raise ParameterError(f'{source}: no "{node_name}:" or "/**:" section with '
                             '"ros__parameters:"')
    flat.pop('use_sim_time', None)  # a standard ROS parameter, owned by rclpy
    return flat


def read_params_file(path: str) -> str:
    """The text of a params file; a ParameterError naming the file if it cannot be read."""
    try:
        with open(path, encoding='utf-8') as fh:
            return fh.read()
    except OSError as exc:
        raise ParameterError(f'{path}: cannot read params file: {exc.strerror}') from None
    except UnicodeDecodeError as exc:
        raise ParameterError(f'{path}: params file is not UTF-8 text (byte '
                             f'{exc.object[exc.start]:#04x} at offset {exc.start})') from None


def load(*paths: str) -> Params:
    """Load and validate one or more params files; later files override earlier ones."""
    flat: dict[str, Any] = {}
    for path in paths:
        flat.update(flat_from_yaml_text(read_params_file(path), source=str(path)))
    return from_flat(flat, source=', '.join(str(p) for p in paths) or 'defaults')


def markdown_table() -> str:
    """The parameter reference table, for the README."""
    rows = ['| parameter | symbol | unit | default | equation | meaning |',
            '|---|---|---|---|---|---|']
    for s in SCHEMA:
        if s.default is None:
            default = 'required'
        elif s.kind is tuple:
            default = '[' + ', '.join(s.default) + ']'
        else:
            default = f'{s.default:g}' if s.kind is float else s.default
        rng = ''
        if s.choices:
            rng = (' (each one of ' if s.kind is tuple else ' (') + ' / '.join(s.choices) + ')'
        elif s.kind is float and (s.low != -INF or s.high != INF):
            rng = f" ({'>' if s.low_open else '>='} {s.low:g}" + \
                  (f', <= {s.high:g})' if s.high != INF else ')')
        rows.append(f'| `{s.name}` | {s.symbol} | {s.unit} | {default} | {s.equation} | '
                    f'{s.doc}{rng} |')
    return '\n'.join(rows)


if __name__ == '__main__':
    print(markdown_table())
