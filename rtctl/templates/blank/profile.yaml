# yaml-language-server: $schema=schema.json
# __NAME__: a blank machine to make your own (rtctl new --template blank): a first-order plant, a minimal PI program.
# Rename the channels to your sensor and actuator, put your plant's gain and time constant in the path
# (or name your own PlantModel: model: ./plant.py:MyPlant), and write your logic in program.py.
name: __NAME__
description: a first-order plant held at its set-point by a minimal PI program
scan: {period: 10 ms, watchdog: {sensitivity: 10, hard_limit: 500 ms}}
plant:
  model: transfer-function
  params:
    inputs: [actuator]
    outputs: [measurement]
    paths:
      # y / u = gain / (time_constant s + 1): here 2 units per V, 0.5 s
      - {input: actuator, output: measurement, numerator: [2.0], denominator: [0.5, 1.0]}
io:
  inputs:
    - {name: y, unit: "1", signal: measurement, scaling: {raw: [0, 65535], eng: [0, 20]}}
  outputs:
    - {name: u, unit: V, signal: actuator, limits: [0 V, 10 V], safe: 0 V, scaling: {raw: [0, 65535], eng: [0 V, 10 V]}}
  links:
    modbus-tcp:
      inputs:
        - {signal: measurement, address: 0, type: uint16}
      counter: 1
      outputs:
        - {signal: actuator, address: 10, type: uint16}
controller: main
controllers:
  main:
    kind: ./program.py:make
    summary: a minimal PI loop
    params: {setpoint: 5.0, gain: 1.0, integral_time: 0.5 s}
settle: {signal: input:y, setpoint: 5.0, band: 2 %, settling_time: 3 s}
