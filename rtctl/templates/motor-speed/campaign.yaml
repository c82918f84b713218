# __NAME__'s speed loop with a heavier rotor and more load (rtctl campaign __NAME__/campaign.yaml).
name: __NAME__-robustness
description: the PID speed loop with the inertia and the load torque off nominal
profile: __NAME__.yaml
duration: 2 s
trials: 2
seed: 0
time_limit: 60 s
references: {speed: 1000 rpm}
settle: {speed: 20 rpm}
parameters:
  plant.inertia: {grid: [80 %, 100 %, 150 %], relative: true}
  plant.load_torque: {uniform: [0 N*m, 0.03 N*m]}
