# cp1h-cart's default controller swinging up from hanging at rest over the full grid of pendulum length and mass
# 0.8-1.2 (7 x 7 points), three noise seeds per point (issue 25): the identification rung must find each rod's
# own frequency, and the swing-up must catch every one near the centre.
name: cp1h-cart-swing-up-grid
description: default controller from hanging at rest, pendulum length and mass on a 7 x 7 grid 0.8-1.2, 3 noise seeds each
profile: cp1h-cart
controllers: [default]          # the profile's default controller, whichever it is
duration: 20 s
trials: 3                       # per grid point: three draws of the sensor noise
seed: 0
time_limit: 120 s
parameters:
  # a uniform rod, as campaigns/cp1h-cart-swing-up.yaml: mass scales the inertia; length the com distance and,
  # squared, the inertia
  pendulum mass: {grid: [80 %, 86.667 %, 93.333 %, 100 %, 106.667 %, 113.333 %, 120 %], relative: true,
                  targets: {plant.pendulum_mass: 1, plant.pendulum_inertia: 1}}
  pendulum length: {grid: [80 %, 86.667 %, 93.333 %, 100 %, 106.667 %, 113.333 %, 120 %], relative: true,
                    targets: {plant.pendulum_length: 1, plant.pendulum_com_distance: 1, plant.pendulum_inertia: 2}}
  noise.pendulum_angle: {value: 0.1 deg}
  initial.pendulum_angle: {value: 180 deg}              # hanging at rest
