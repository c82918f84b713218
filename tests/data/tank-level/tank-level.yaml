# A water tank's level loop on the generic block-diagram plant (an example profile for rtctl's own machines).
name: tank-level
description: tank level held by a PI program driving the inflow pump (block-diagram plant)
scan: {period: 10 ms, watchdog: {sensitivity: 5, hard_limit: 200 ms}, realtime: {priority: null}}
plant:
  model: block-diagram
  params:
    inputs: [pump]                 # V at the pump motor
    outputs: [level_reading]       # m, what the level transmitter reports
    blocks:
      - {name: pump_ramp, type: rate_limit, input: pump, params: {rising: 40, falling: 40}}   # V/s
      - {name: pump_flow, type: lag, input: pump_ramp, params: {time_constant: 0.3 s, gain: 4.0e-4}}  # m^3/s per V
      - {name: outflow, type: gain, input: level, params: {gain: 2.0e-3}}         # m^3/s per m of head
      - {name: net_flow, type: sum, inputs: [pump_flow, -outflow]}
      - {name: level, type: integrator, input: net_flow, params: {gain: 100, low: 0, high: 1.2}}  # 1/area, 1/m^2
      - {name: level_reading, type: dead_time, input: level, params: {delay: 20 ms}}
  initial: {level: 0.1}
  max_step: 2 ms
io:
  inputs:
    - {name: level, unit: m, signal: level_reading, scaling: {raw: [0, 4095], eng: [0 m, 1.2 m]}}
  outputs:
    - {name: pump, unit: V, limits: [0 V, 10 V], scaling: {raw: [0, 32767], eng: [0 V, 10 V]}}
  links:
    modbus-tcp:
      inputs:
        - {signal: level_reading, address: 0, type: uint16}
      counter: 1
      outputs:
        - {signal: pump, address: 10, type: uint16}
controller: pi
controllers:
  pi:
    kind: ./pi_loop.py:PILoop
    summary: PI level control
    params: {measured: level, actuator: pump, setpoint: 0.5 m, proportional_gain: 40, integral_time: 2 s,
             low: 0 V, high: 10 V}
settle: {signal: input:level, setpoint: 0.5 m, band: 2 %, settling_time: 8 s, overshoot: 10 %}
