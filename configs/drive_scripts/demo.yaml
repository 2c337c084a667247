# The scripted demo of `aerohandling drive` (format: docs/drive.md, "Scripted sessions"):
# a keyboard driver who corrects the drift with short taps and rates every run.
#   aerohandling drive --script demo --out results/demo                 # headless, fast
#   aerohandling drive --script demo --window --realtime                # watch it
#   aerohandling evaluate --ratings --out results/demo                  # the report
description: Small corrections by keyboard taps; ratings by keys and by mouse.
session: demo
input: keyboard
runs:                                 # run i of the session replays runs[i mod 2]
  - steer:                            # t: s from the run's start
      - {t: 1.50, press: left}        # 20 deg/s while held: 0.6 deg of steering-wheel angle
      - {t: 1.53, release: left}
      - {t: 2.00, press: right}       # and back to the centre
      - {t: 2.03, release: right}
      - {t: 4.00, press: left}
      - {t: 4.03, release: left}
      - {t: 4.60, press: right}
      - {t: 4.63, release: right}
      - {t: 6.50, press: left}
      - {t: 6.53, release: left}
      - {t: 7.00, press: right}
      - {t: 7.03, release: right}
    ratings: {straight_line_stability: 6, steering_effort: 7, yaw_response: 6, linearity: 7}
  - steer:
      - {t: 1.99, press: shift}       # Shift: three times the rate
      - {t: 2.00, press: left}
      - {t: 2.02, release: left}
      - {t: 2.60, press: right}
      - {t: 2.62, release: right}
      - {t: 2.70, release: shift}
      - {t: 5.00, press: left}
      - {t: 5.03, release: left}
      - {t: 5.50, press: right}
      - {t: 5.53, release: right}
      - {t: 8.00, press: left}
      - {t: 8.03, release: left}
      - {t: 8.50, press: right}
      - {t: 8.53, release: right}
    ratings: [8, 7, 7, 8]             # in the session's attribute order
    enter: mouse                      # click the boxes, then Submit
