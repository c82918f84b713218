name: tank-drain
description: the level PI against a drain ±30 % and two gains
profile: tank.yaml
duration: 120 s
trials: 2
seed: 3
references: {level: 0.5}
settle: {level: 10 mm}
parameters:
  plant.outflow_coefficient: {uniform: [70 %, 130 %], relative: true}
  controller.proportional_gain: {grid: [5, 20]}
