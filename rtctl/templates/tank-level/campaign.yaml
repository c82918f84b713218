# __NAME__'s level loop under a changed tank and a slower link (rtctl campaign __NAME__/campaign.yaml).
name: __NAME__-robustness
description: the PI level loop with the gain ±20 % and link latency 0-4 ms, from random initial levels
profile: __NAME__.yaml
duration: 20 s
trials: 2
seed: 0
time_limit: 60 s
references: {level: 0.5 m}
settle: {level: 2 cm}
parameters:
  controller.gain: {grid: [32, 40, 48]}
  link.latency: {grid: [0 ms, 4 ms]}
  initial.level: {uniform: [0 m, 0.3 m]}
