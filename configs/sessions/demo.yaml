# A short blind A/B session to try `aerohandling drive` (or to watch the scripted demo):
# baseline vs combi_lamp_vg, 2 blocks x 2 cars x 10 s, counterbalanced (ABBA or BAAB).
# Drive it:       aerohandling drive --session demo --rater NAME
# Watch a script: aerohandling drive --script demo --window --realtime   (docs/drive.md)
name: demo
description: >-
  Baseline vs combi_lamp_vg at 120 km/h on a straight with a light crosswind, 2 blocks x 2
  cars x 10 s, blind, ratings of the seed's four attributes.
seed: 7
reference: baseline
configurations: [baseline, combi_lamp_vg]
repetitions: 2
duration: 10.0
scenario: straight
env:
  speed_kmh: 120.0
  road_class: A
  turbulence_intensity: 0.03
attributes: [straight_line_stability, steering_effort, yaw_response, linearity]
labels: per_run
paired_seeds: true
on_departure: continue
