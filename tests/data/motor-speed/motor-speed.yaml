# A DC motor's speed loop on the user's own PlantModel (./motor_plant.py) and PI program.
name: motor-speed
description: DC motor speed held by a PI program driving the armature voltage (user's own PlantModel)
scan: {period: 10 ms, watchdog: {sensitivity: 5, hard_limit: 200 ms}, realtime: {priority: null}}
plant:
  model: ./motor_plant.py:MotorPlant
  params: {resistance: 1 ohm, inductance: 10 mH, torque_constant: 0.05 N*m/A, inertia: 0.01 kg*m^2}
  max_step: 1 ms
io:
  inputs:
    - {name: speed, unit: rad/s, scaling: {raw: [0, 65535], eng: [0 rad/s, 300 rad/s]}}
  outputs:
    - {name: voltage, unit: V, limits: [-12 V, 12 V], scaling: {raw: [-32768, 32767], eng: [-24 V, 24 V]}}
  links:
    modbus-tcp:
      inputs:
        - {signal: speed, address: 0, type: uint16}
      counter: 1
      outputs:
        - {signal: voltage, address: 10, type: int16}
controller: pi
controllers:
  pi:
    kind: ../tank-level/pi_loop.py:PILoop
    summary: PI speed control
    params: {measured: speed, actuator: voltage, setpoint: 100 rad/s, proportional_gain: 1, integral_time: 0.5 s,
             low: -12 V, high: 12 V}
settle: {signal: input:speed, setpoint: 100 rad/s, band: 2 %, settling_time: 4 s, overshoot: 10 %}
