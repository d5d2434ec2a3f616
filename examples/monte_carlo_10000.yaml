# Monte Carlo over production scatter: 10,000 cars around the Table 5.2 car, complex steering
# model, a 5 s step steer at 100 km/h (1 kHz physics, yaw rate sampled at 100 Hz for the KPIs).
#
#   vehicle_sim_sweep examples/monte_carlo_10000.yaml -o results/monte_carlo
#   vehicle_sim_sweep examples/monte_carlo_10000.yaml -o results/monte_carlo --scheduler tcp://host:8786
#
# Loading (mass), its yaw inertia at a constant radius of gyration (derived), tyre cornering
# stiffnesses (truncated: tyres outside +-3 sigma are rejected at incoming inspection), steering
# ratio tolerance, assist ratio.  results.parquet has one row per car; kpis_step_steer*.png the
# response times and gains over each parameter, pairs_*.png their pairwise scatter.
base: ../config/default.yaml
set: {steering.model: complex}
vary:
  vehicle.mass: {distribution: normal, mean: 1700.0, std: 60.0}
  tyres.cornering_stiffness_front: {distribution: truncated_normal, mean: 220000.0, std: 11000.0,
                                    low: 187000.0, high: 253000.0}
  tyres.cornering_stiffness_rear: {distribution: truncated_normal, mean: 220000.0, std: 11000.0,
                                   low: 187000.0, high: 253000.0}
  steering.ratio: {distribution: uniform, low: 15.8, high: 16.2}
  steering.assist_ratio: {distribution: uniform, low: 1.0, high: 1.2}
samples: 10000
seed: 2026
derived:
  vehicle.yaw_inertia: 2600.0 * vehicle.mass / 1700.0
speeds_kmh: [100.0]
tests: [{name: step_steer, amplitude: 0.05, duration: 5.0}]
