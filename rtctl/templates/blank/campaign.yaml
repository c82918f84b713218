# __NAME__'s loop with a slower plant and a slower link (rtctl campaign __NAME__/campaign.yaml).
name: __NAME__-robustness
description: the PI loop with its gain off nominal and link latency 0-4 ms
profile: __NAME__.yaml
duration: 5 s
trials: 2
seed: 0
time_limit: 60 s
references: {y: 5.0}
settle: {y: 0.1}
parameters:
  controller.gain: {grid: [0.5, 1.0, 2.0]}
  link.latency: {grid: [0 ms, 4 ms]}
