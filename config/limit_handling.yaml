# Limit handling: the Table 5.2 car on nonlinear tyres (docs/tyres.md).
# The chapter's Table 5.2 car (Pfeffer & Braess, Steering Handbook ch. 5): m = 1700 kg,
# l = 2.8 m, lF = lR = 1.4 m, Jz = 2600 kg m^2, CaF = CaR = 220000 N/rad, with the steering of
# config/complex.yaml (iS = 16, r = 0.020 m caster + 0.025 m pneumatic trail, CR = 30000,
# CT = 75.5 N m/rad, column and rack friction).
# Tyres: Magic Formula 5.2 with the MSC ADAMS pac2002_235_60R16.tir coefficients (the
# tyres.magic_formula.* defaults; TYRES.md set A, CommonRoad's tyre), two tyres per axle,
# scaled (match_linear) so that at small slip the car is exactly its linear configuration:
# LKY = 220000 / (2 x 77.1 kN/rad at 4169 N per tyre) = 1.43 per axle, LTR = 25 mm / 28.0 mm.
# Body: CG height 0.55 m and tracks 1.55 m (a mid-size saloon, cf. CommonRoad's BMW 320i:
# h = 0.57 m, T = 1.39 m; TYRES.md 3.2 example car: 0.55 m, 1.55 m); the front axle takes 65 %
# of the lateral load transfer (an understeering roll-stiffness split; TYRES.md: 0.55-0.65 is
# usual, no public source) with a 0.1 s lag (body roll); no aerodynamic lift.
# Relaxation: the tyres' own MF 5.2 length at the static load (PTY1/PTY2: 0.54 m).
# Road: mu = 1 (dry); set road.friction (or publish road_friction_cmd) for wet (0.7), snow (0.3).
# Units: SI, radians. Signs: ISO 8855 (left turn positive).
vehicle_sim:
  ros__parameters:
    vehicle:
      mass: 1700.0
      yaw_inertia: 2600.0
      cg_to_front_axle: 1.4
      cg_to_rear_axle: 1.4
      cg_height: 0.55
      track_front: 1.55
      track_rear: 1.55
      load_transfer_share_front: 0.65
      load_transfer_time_constant: 0.1
    tyres:
      model: magic_formula
      cornering_stiffness_front: 220000.0
      cornering_stiffness_rear: 220000.0
    road:
      friction: 1.0
    steering:
      model: complex
      ratio: 16.0
      torsion_bar_stiffness: 75.5
      axle_stiffness: 30000.0
      assist_ratio: 1.0
      caster_trail: 0.020
      pneumatic_trail: 0.025
    simulation:
      physics_rate_hz: 1000.0
      initial_speed: 22.222222222222221   # 80 km/h
