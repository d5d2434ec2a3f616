# Default: Table 5.2 car, simple steering model (inertia and damping, no friction).
# The chapter's Table 5.2 car (Pfeffer & Braess, Steering Handbook ch. 5): m = 1700 kg,
# l = 2.8 m, lF = lR = 1.4 m, Jz = 2600 kg m^2, CaF = CaR = 220000 N/rad.
# Steering (Table 5.2's steering rows were lost in the OCR; chosen here, see README "Table 5.2"):
#   iS = 16 (mid-size car: 14-18), r = r_tau + rP = 0.020 + 0.025 m (caster + pneumatic trail),
#   CR = 30000 N m/rad (tie rods + wheel mounting), CT = 75.5 N m/rad (1.32 N m/deg torsion bar).
#   With AS = 1: CS = 11755 N m/rad (5.27), CaF,eff = 119422 N/rad (5.28; Table: 119438, -0.014 %).
#   With AS = 2: CS = 16891 N m/rad,        CaF,eff = 138705 N/rad (Table: 138715, -0.008 %).
# Units: SI, radians. Signs: ISO 8855 (left turn positive).
/**:   # any node name and namespace (-r __node:=sim1, -r __ns:=/car2)
  ros__parameters:
    vehicle:
      mass: 1700.0
      yaw_inertia: 2600.0
      cg_to_front_axle: 1.4
      cg_to_rear_axle: 1.4
    tyres:
      cornering_stiffness_front: 220000.0
      cornering_stiffness_rear: 220000.0
    steering:
      model: simple
      ratio: 16.0
      torsion_bar_stiffness: 75.5
      axle_stiffness: 30000.0
      assist_ratio: 1.0
      caster_trail: 0.020
      pneumatic_trail: 0.025
    simulation:
      physics_rate_hz: 1000.0
      initial_speed: 22.222222222222221   # 80 km/h
