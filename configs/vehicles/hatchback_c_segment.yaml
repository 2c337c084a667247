# Default C-segment hatchback for the yaw-roll single-track, steering and half-car ride models.
# SI units, angles in rad, ISO 8855 axes (x forward, y left, z up).
# Sources: "seed" = ../shared/reference/seed-paper.md (copied facts in docs/physics.md);
# "domain §2" = synthesis of Civic/TSX/NHTSA data and the CommonRoad Ford Escort set.
name: hatchback_c_segment
description: C-segment hatchback at 120 km/h (the seed paper's track-test speed)
speed: {value: 33.3333, unit: m/s, source: "seed §3.3: speed maintained at 120 km/h"}
gravity: {value: 9.80665, unit: m/s^2, source: "standard gravity (ISO 80000-3)"}

chassis:
  mass: {value: 1400.0, unit: kg, source: "domain §2 (C-segment synthesis)"}
  sprung_mass: {value: 1250.0, unit: kg, source: "domain §2"}
  yaw_inertia: {value: 2500.0, unit: kg m^2, source: "domain §2"}
  roll_inertia: {value: 480.0, unit: kg m^2, estimate: true, note: "mid of domain §2 range 450-520"}
  pitch_inertia: {value: 2400.0, unit: kg m^2, estimate: true, note: "mid of domain §2 range 2300-2600"}
  yaw_roll_product: {value: 0.0, unit: kg m^2, estimate: true, note: "Ixz neglected (small for passenger cars)"}
  cg_to_front_axle: {value: 1.05, unit: m, source: "domain §2"}
  cg_to_rear_axle: {value: 1.57, unit: m, source: "domain §2"}
  cg_height: {value: 0.55, unit: m, source: "domain §2"}
  track_front: {value: 1.52, unit: m, estimate: true, note: "typical C-segment track"}
  track_rear: {value: 1.52, unit: m, estimate: true, note: "typical C-segment track"}

roll:
  roll_centre_height_front: {value: 0.08, unit: m, source: "domain §2 range 0.05-0.10"}
  roll_centre_height_rear: {value: 0.15, unit: m, source: "domain §2 range 0.10-0.25"}
  roll_stiffness: {value: 75000.0, unit: N m/rad, source: "domain §2 range 60-90 kN m/rad (mid)"}
  roll_damping: {value: 4500.0, unit: N m s/rad, source: "domain §2 range 3-6 kN m s/rad (mid)"}
  front_share: {value: 0.55, unit: "1", estimate: true, note: "front-biased roll stiffness, typical FWD hatchback"}
  roll_steer_front: {value: 0.0, unit: rad/rad, estimate: true, note: "off by default; option"}
  roll_steer_rear: {value: 0.0, unit: rad/rad, estimate: true, note: "off by default; option"}

tyres:
  cornering_stiffness_front: {value: 85000.0, unit: N/rad, source: "domain §2 effective axle value"}
  cornering_stiffness_rear: {value: 125000.0, unit: N/rad, source: "domain §2 effective axle value"}
  relaxation_length: {value: 0.45, unit: m, source: "domain §2 range 0.3-0.6 m (mid)"}
  friction_coefficient: {value: 1.0, unit: "1", estimate: true, note: "dry asphalt"}
  shape_factor: {value: 1.3, unit: "1", estimate: true, note: "Magic Formula C typical for lateral force"}
  curvature_factor: {value: -0.5, unit: "1", estimate: true, note: "Magic Formula E, gentle peak"}
  load_sensitivity: {value: 2.0, unit: "1", estimate: true, note: "cornering stiffness peaks at 2x nominal load"}
  pneumatic_trail: {value: 0.0275, unit: m, source: "domain §2 range 25-30 mm"}
  caster_trail: {value: 0.0175, unit: m, source: "domain §2 range 15-20 mm"}

steering:
  ratio: {value: 15.0, unit: rad/rad, source: "domain §2 (14-16 measured on Civic/TSX)"}
  wheel_inertia: {value: 0.04, unit: kg m^2, source: "domain §2"}
  column_damping: {value: 0.05, unit: N m s/rad, estimate: true, note: "column bearings"}
  column_friction: {value: 0.2, unit: N m, estimate: true, note: "column bearings and seals"}
  torsion_bar_stiffness: {value: 150.0, unit: N m/rad, source: "domain §2 range 140-170"}
  lower_inertia: {value: 0.06, unit: kg m^2, estimate: true, note: "rack 25 kg, wheels and EPS motor referred to the pinion"}
  lower_damping: {value: 3.0, unit: N m s/rad, estimate: true, note: "EPS damping control, rack mode zeta ~0.35"}
  lower_friction: {value: 1.0, unit: N m, source: "domain §2 range 0.5-1.5 N m at the wheel"}
  friction_velocity: {value: 0.1, unit: rad/s, estimate: true, note: "tanh smoothing of Coulomb friction"}
  assist_gain_standstill: {value: 3.0, unit: "1", estimate: true, note: "EPS boost at parking speed"}
  assist_speed: {value: 20.0, unit: m/s, estimate: true, note: "gain A(U) = A0/(1+(U/Ua)^2): 0.79 at 120 km/h"}
  assist_deadband: {value: 0.3, unit: N m, estimate: true, note: "small EPS deadband (domain §2)"}
  max_wheel_angle: {value: 8.0, unit: rad, estimate: true, note: "about 1.3 turns lock to centre"}
  max_wheel_rate: {value: 10.0, unit: rad/s, estimate: true, note: "fast human steering ~600 deg/s"}
  max_wheel_torque: {value: 15.0, unit: N m, estimate: true, note: "comfortable one-hand limit"}

ride:
  sprung_mass: {value: 1250.0, unit: kg, source: "domain §2"}
  pitch_inertia: {value: 2400.0, unit: kg m^2, estimate: true, note: "mid of domain §2 range 2300-2600"}
  cg_to_front_axle: {value: 1.05, unit: m, source: "domain §2"}
  cg_to_rear_axle: {value: 1.57, unit: m, source: "domain §2"}
  spring_front: {value: 21900.0, unit: N/m, source: "domain §2, CommonRoad Ford Escort set"}
  spring_rear: {value: 21900.0, unit: N/m, source: "domain §2, CommonRoad Ford Escort set"}
  damper_front: {value: 1459.0, unit: N s/m, source: "domain §2, CommonRoad Ford Escort set"}
  damper_rear: {value: 1459.0, unit: N s/m, source: "domain §2, CommonRoad Ford Escort set"}
  unsprung_mass: {value: 32.8, unit: kg, source: "domain §2, CommonRoad Ford Escort set"}
  tyre_stiffness: {value: 189800.0, unit: N/m, source: "domain §2, CommonRoad Ford Escort set"}

aero:
  length: {value: 4.226, unit: m, source: "seed §3.1"}
  frontal_area: {value: 2.126, unit: m^2, source: "seed §3.1"}
  air_density: {value: 1.204, unit: kg/m^3, source: "ISA air at 20 degC, sea level"}
  ref_point_x: {value: -0.26, unit: m, source: "derived: mid-wheelbase (a - b)/2 = a - L/2 (front axle +a, rear -b from the CG)"}
  ref_point_z: {value: -0.55, unit: m, source: "derived: ground plane, -cg_height"}
  drag_coefficient: {value: 0.30, unit: "1", estimate: true, note: "typical hatchback; seed gives no value"}
  lift_coefficient: {value: 0.10, unit: "1", estimate: true, note: "typical hatchback; seed gives no value"}
  pitch_coefficient: {value: 0.02, unit: "1", estimate: true, note: "typical hatchback; seed gives no value"}
