# Where the default controller's swing-up stops working: pendulum length 0.6-1.6 x nominal (nominal mass), three
# noise seeds per length, from hanging at rest (issue 25; docs/plc-flow.md names what sets each edge).
name: cp1h-cart-swing-up-wide
description: default controller from hanging at rest, pendulum length 0.6-1.6 (11 points), 3 noise seeds each
profile: cp1h-cart
controllers: [default]          # the profile's default controller, whichever it is
duration: 20 s
trials: 3                       # per length: three draws of the sensor noise
seed: 0
time_limit: 120 s
parameters:
  pendulum length: {grid: [60 %, 70 %, 80 %, 90 %, 100 %, 110 %, 120 %, 130 %, 140 %, 150 %, 160 %], relative: true,
                    targets: {plant.pendulum_length: 1, plant.pendulum_com_distance: 1, plant.pendulum_inertia: 2}}
  noise.pendulum_angle: {value: 0.1 deg}
  initial.pendulum_angle: {value: 180 deg}              # hanging at rest
