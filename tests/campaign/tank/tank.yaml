name: tank
description: a tank level loop on a user's plant and program (no pendulum, no machine)
scan: {period: 100 ms, watchdog: {sensitivity: 5, hard_limit: 2 s}}
plant:
  model: ./tank_plant.py:Tank
  params: {area: 0.5, outflow_coefficient: 0.02}
  initial: {level: 0.2}
  max_step: 10 ms
io:
  inputs:
    - {name: level, unit: m}
  outputs:
    - {name: pump_voltage, unit: V, limits: [0 V, 10 V]}
controller: pi
controllers:
  pi:
    kind: ./level_pi.py:make
    params: {setpoint: 0.5 m, proportional_gain: 20, integral_time: 20 s}
