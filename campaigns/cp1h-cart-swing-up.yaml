# cp1h-cart's default controller swinging up from hanging at rest, under ±20 % pendulum mass and length and twice
# seed 000's sensor noise: the identification rung must find each rod's own pendulum frequency (the swing-up rungs
# start from the nominal one), so this is where they are tested.
name: cp1h-cart-swing-up
description: default controller from hanging at rest, pendulum mass and length ±20 %, angle noise 0.1 deg
profile: cp1h-cart
controllers: [default]          # the profile's default controller, whichever it is
duration: 20 s
trials: 60
seed: 0
time_limit: 120 s
parameters:
  # a uniform rod: its mass scales the inertia too; its length scales the centre-of-mass distance and,
  # squared, the inertia (the plant's dynamics use the com distance and inertia, not the length itself)
  pendulum mass: {uniform: [80 %, 120 %], relative: true,
                  targets: {plant.pendulum_mass: 1, plant.pendulum_inertia: 1}}
  pendulum length: {uniform: [80 %, 120 %], relative: true,
                    targets: {plant.pendulum_length: 1, plant.pendulum_com_distance: 1, plant.pendulum_inertia: 2}}
  noise.pendulum_angle: {value: 0.1 deg}
  initial.pendulum_angle: {value: 180 deg}              # hanging at rest
