# yaml-language-server: $schema=schema.json
# __NAME__: a DC motor whose speed a PID program holds through the drive voltage (rtctl new --template motor-speed).
# The motor is your own PlantModel in plant.py; put your motor's datasheet figures in plant.params.
name: __NAME__
description: DC motor speed held by a PID block on the drive voltage (PlantModel in plant.py)
scan: {period: 10 ms, watchdog: {sensitivity: 10, hard_limit: 250 ms}}
plant:
  model: ./plant.py:DcMotor
  params:
    resistance: 1.0 ohm
    inductance: 1 mH
    torque_constant: 0.05 N*m/A
    back_emf_constant: 0.05 V*s/rad
    inertia: 1.0e-4 kg*m^2
    friction: 1.0e-5 N*m*s/rad
    load_torque: 0.01 N*m
  max_step: 0.5 ms
io:
  inputs:
    # a tachometer or an encoder's speed estimate, 16-bit over +-400 rad/s (+-3820 rpm)
    - {name: speed, unit: rad/s, noise: 0.2 rad/s, scaling: {raw: [-32768, 32767], eng: [-400 rad/s, 400 rad/s]}}
  outputs:
    - {name: voltage, unit: V, limits: [-24 V, 24 V], safe: 0 V, scaling: {raw: [-32768, 32767], eng: [-24 V, 24 V]}}
  links:
    # The drive as a Modbus TCP device (rtctl run --io modbus-tcp://HOST:PORT); rtctl hil serve emulates it.
    modbus-tcp:
      inputs:
        - {signal: speed, address: 0, type: int16}
      counter: 1
      outputs:
        - {signal: voltage, address: 10, type: int16}
controller: speed
controllers:
  speed:
    kind: ./program.py:make
    summary: PID speed control with an acceleration ramp, a stall trip and an overspeed trip
    params:
      setpoint: 1000 rpm
      acceleration: 500           # rad/s per s (4775 rpm per s): the set-point's ramp
      gain: 0.05                  # V per rad/s of speed error
      integral_time: 40 ms
      derivative_time: 0 ms
      stall_delay: 1 s
      overspeed: 2500 rpm
settle: {signal: input:speed, setpoint: 1000 rpm, band: 2 %, settling_time: 1 s, overshoot: 10 %}
