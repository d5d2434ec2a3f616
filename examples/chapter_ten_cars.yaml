# The chapter's ten-car comparison (Pfeffer & Braess ch. 5, Figs. 5.11-5.16 style):
# variations of a mid-size car "in the normal tuning area", one parameter at a time, complex
# steering model, over 20-200 km/h.  Table 5.3, which lists the chapter's variations, was lost in
# the OCR; the chapter names the parameters with the greatest influence (mass and its
# distribution, front and rear cornering stiffness, steering ratio, castor offset, "bottom-top"
# steering elasticity), and these are the ones varied here, by amounts within a tuning range.
#
#   vehicle_sim_sweep examples/chapter_ten_cars.yaml -o results/chapter_ten_cars
#
# cars_characteristics.png then shows yaw gain (cf. Fig. 5.15), lateral-acceleration gain
# (Fig. 5.16), natural yaw frequency and damping (Figs. 5.7/5.8) of the ten cars over speed;
# cars_step_steer(...).png the simulated step-response times of the complex model.
base: ../config/default.yaml
set: {steering.model: complex}
cars:
  - {name: 'car 1: Table 5.2'}
  - {name: 'car 2: m 1900 kg', vehicle.mass: 1900.0, vehicle.yaw_inertia: 2906.0}
  - {name: 'car 3: Jz 3000 kg m2', vehicle.yaw_inertia: 3000.0}
  - {name: 'car 4: lF 1.25 m (front-heavy)', vehicle.cg_to_front_axle: 1.25,
     vehicle.cg_to_rear_axle: 1.55}
  - {name: 'car 5: CaF 180 kN/rad', tyres.cornering_stiffness_front: 180000.0}
  - {name: 'car 6: CaR 260 kN/rad', tyres.cornering_stiffness_rear: 260000.0}
  - {name: 'car 7: iS 14', steering.ratio: 14.0}
  - {name: 'car 8: iS 18', steering.ratio: 18.0}
  - {name: 'car 9: caster trail 35 mm', steering.caster_trail: 0.035}
  - {name: 'car 10: CR 20 kN m/rad', steering.axle_stiffness: 20000.0}
speeds_kmh: [20.0, 30.0, 40.0, 50.0, 60.0, 70.0, 80.0, 90.0, 100.0, 110.0, 120.0, 130.0, 140.0,
             150.0, 160.0, 170.0, 180.0, 190.0, 200.0]
tests:
  - characteristics
  - {name: step_steer, amplitude: 0.1, duration: 5.0}
