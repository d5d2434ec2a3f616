# The issue's minimal study: 3 masses x 3 rear cornering stiffnesses, closed-form characteristics
# at 60 and 100 km/h -> 18 rows.   vehicle_sim_sweep examples/minimal.yaml -o results/minimal
base: config/default.yaml
vary:
  vehicle.mass: {values: [1500.0, 1700.0, 1900.0]}
  tyres.cornering_stiffness_rear: {range: [180000.0, 260000.0], count: 3}
speeds_kmh: [60.0, 100.0]
tests: [characteristics]      # closed forms; any `vehicle_sim_test` name as well
