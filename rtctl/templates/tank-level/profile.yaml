# yaml-language-server: $schema=schema.json
# __NAME__: a water tank whose level a PI program holds by driving the inflow pump (rtctl new --template tank-level).
# The plant is rtctl's generic block-diagram plant, wired here by signal name; change it to your tank.
name: __NAME__
description: tank level held by a PI block on the inflow pump (block-diagram plant)
scan: {period: 10 ms, watchdog: {sensitivity: 10, hard_limit: 500 ms}}
plant:
  model: block-diagram
  params:
    inputs: [pump]                 # V at the pump motor
    outputs: [level_reading]       # m, what the level transmitter reports
    blocks:
      - {name: pump_ramp, type: rate_limit, input: pump, params: {rising: 40, falling: 40}}          # V/s: the motor's run-up
      - {name: pump_flow, type: lag, input: pump_ramp, params: {time_constant: 0.3 s, gain: 4.0e-4}}  # m^3/s per V
      - {name: outflow, type: gain, input: level, params: {gain: 2.0e-3}}                           # m^3/s per m of head
      - {name: net_flow, type: sum, inputs: [pump_flow, -outflow]}
      - {name: level, type: integrator, input: net_flow, params: {gain: 100, low: 0, high: 1.2}}     # 1 / (0.01 m^2 area)
      - {name: level_reading, type: dead_time, input: level, params: {delay: 20 ms}}                 # transmitter delay
  initial: {level: 0.1}
  max_step: 2 ms
io:
  inputs:
    - {name: level, unit: m, signal: level_reading, noise: 1 mm, scaling: {raw: [0, 4095], eng: [0 m, 1.2 m]}}
  outputs:
    - {name: pump, unit: V, limits: [0 V, 10 V], safe: 0 V, scaling: {raw: [0, 32767], eng: [0 V, 10 V]}}
  links:
    # The level transmitter and the pump drive as one Modbus TCP device (rtctl run --io modbus-tcp://HOST:PORT);
    # rtctl hil serve --link modbus-tcp emulates it.  Register 1 is the device's sample counter.
    modbus-tcp:
      inputs:
        - {signal: level_reading, address: 0, type: uint16}
      counter: 1
      outputs:
        - {signal: pump, address: 10, type: uint16}
controller: level
controllers:
  level:
    kind: ./program.py:make
    summary: PI level control with a ramped set-point, a high-level alarm and an overflow trip
    params:
      setpoint: 0.5 m
      setpoint_rate: 0.2 m/s
      gain: 40                     # V per m of level error
      integral_time: 2 s
      high_level: 1.0 m
      alarm_delay: 2 s
      trip_level: 1.15 m
settle: {signal: input:level, setpoint: 0.5 m, band: 2 %, settling_time: 8 s, overshoot: 10 %}
