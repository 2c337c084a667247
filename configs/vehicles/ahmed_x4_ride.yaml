# Half-car for the seed's Fig. 7: the Ahmed model scaled x4 (L = 4.176 m, A = 1.792 m^2) on a
# four-DOF suspension "based on Kojima et al." (seed §2.3, ref. 15). The seed gives no numbers
# for this suspension, so every value below is a documented estimate for a mid-size passenger
# car of that length (per corner; both sides equal). SI units, theta nose up (seed sign).
# Aero parameters: configs/aero/ahmed_12p5.yaml mapped with aerohandling.aero_models.transient.full_scale.
name: ahmed_x4_ride
description: Ahmed model x4 (L = 4.18 m) on a passenger-car half-car, Fig. 7 of the seed
speed: {value: 40.0, unit: m/s, estimate: true,
        note: "Fig. 7 speed not stated in the seed; the tunnel speed 40 m/s (144 km/h) is kept, so full-scale f* = f x 4.176/40"}
ride:
  sprung_mass: {value: 1200.0, unit: kg, estimate: true,
                note: "mid-size car of 4.2 m length; not in the seed (Kojima et al. values not in reach)"}
  pitch_inertia: {value: 2000.0, unit: kg m^2, estimate: true,
                  note: "radius of gyration 1.29 m, dynamic index k^2/(lf lr) = 0.97"}
  cg_to_front_axle: {value: 1.15, unit: m, estimate: true, note: "wheelbase 2.65 m, 56 % front axle load"}
  cg_to_rear_axle: {value: 1.50, unit: m, estimate: true, note: "wheelbase 2.65 m"}
  spring_front: {value: 22000.0, unit: N/m, estimate: true,
                 note: "per corner; front body bounce ~1.2 Hz (domain §2 CommonRoad set: 21.9 kN/m)"}
  spring_rear: {value: 20000.0, unit: N/m, estimate: true, note: "per corner; rear body bounce ~1.3 Hz"}
  damper_front: {value: 1500.0, unit: N s/m, estimate: true,
                 note: "per corner; body damping ratio ~0.25 (domain §2 CommonRoad set: 1459 N s/m)"}
  damper_rear: {value: 1300.0, unit: N s/m, estimate: true, note: "per corner; body damping ratio ~0.25"}
  unsprung_mass: {value: 35.0, unit: kg, estimate: true, note: "per corner (domain §2 CommonRoad set: 32.8 kg)"}
  tyre_stiffness: {value: 190000.0, unit: N/m, estimate: true,
                   note: "per corner, wheel hop ~12.4 Hz (domain §2 CommonRoad set: 189.8 kN/m)"}
