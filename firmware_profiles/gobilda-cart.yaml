# Seed 001's cart-pole driven by a goBilda 5202 geared DC motor through a belt, Table III.
name: gobilda-cart
description: Seed 001 cart-pole, goBilda 5202 motor on a belt, voltage drive, 1 kHz scan
source: "seed 001 (LQR/PD/MPC cart-pole with actuator dynamics), Table III"
machine: gobilda-cart

scan:
  period: 1 ms                  # seed 001's T_s
  watchdog:
    # The upright pendulum's unstable pole doubles an uncontrolled error in 121 ms: one cycle
    # ending later than that after its release is a fault, and so are 20 consecutive overruns.
    sensitivity: 20
    hard_limit: 120 ms

plant:
  model: motor-cart-pole
  params:
    cart_mass: 0.5              # kg, Table III, M
    pendulum_mass: 0.3          # kg, Table III, m (pole-end)
    pendulum_length: 0.3        # m, Table III, l
    back_emf_constant: 0.0186   # V*s/rad at the motor shaft, Table III, K_v (printed rad/(s·V))
    torque_constant: 0.0135     # N*m/A, Table III, K_t
    rotor_inertia: 0.000007     # kg*m^2, Table III, I_r
    gear_ratio: 26.9            # Table III, N_r
    winding_resistance: 1.3     # ohm, Table III, R_w
    pulley_radius: 0.006        # m, Table III, r_m
    gravity: 9.81               # m/s^2 (not in Table III)
  initial:
    pendulum_angle: 3 deg       # a small tilt so the stand-in has something to do
  max_step: 1 ms

io:
  fault:
    # A lost link is retried every 5 ms, backing off to 20 ms: without control the pendulum's error doubles
    # in 121 ms, so after the link returns the runtime must be back within a few of those; the default
    # back-off (50 ms to 2 s) would leave it blind for far longer.  50 bad cycles (50 ms) are a fault.
    hold_cycles: 3
    fault_cycles: 50
    reconnect_min: 5 ms
    reconnect_max: 20 ms
  backend: sim
  inputs:
    - name: cart_position
      unit: m
      # motor encoder 751.8 counts per output revolution (5202-0002-0027), 2π r_m = 37.699 mm per rev:
      # 100 output revolutions each way
      scaling: {raw: [-75180, 75180], eng: [-3.7699111843077517, 3.7699111843077517]}
    - name: pendulum_angle
      unit: rad                 # 0 upright, unwrapped incremental encoder
      scaling: {raw: [-409600, 409600], eng: [-100 rev, 100 rev]}   # 4096 counts/rev
    - name: cart_velocity
      unit: m/s
      scaling: {raw: [-1000000, 1000000], eng: [-100, 100]}        # 0.1 mm/s per count (assumption)
    - name: pendulum_rate
      unit: rad/s
      scaling: {raw: [-1000000, 1000000], eng: [-1000, 1000]}      # 1 mrad/s per count (assumption)
  outputs:
    - name: voltage
      unit: V
      # mV; an int16 word would stop at ±32.767 V, short of the seed's 36 V peak, so the
      # word is read as 32 bits (a deviation from "int16", see the plant report)
      scaling: {raw: [-36000, 36000], eng: [-36 V, 36 V]}
      limits: [-36 V, 36 V]
      safe: 0 V
      limiter: {continuous: 12 V, peak: 36 V, allowance: 1.5 s}    # seed 001's overvoltage rule

  links:
    # A microcontroller board with the motor driver and both encoders, rtctl's framed serial protocol
    # (rtctl run --io serial:///dev/ttyACM0).  At 1 kHz one exchange (12 B + 26 B) needs 2 Mbaud or a
    # USB CDC link; at 115200 baud it takes 3.3 ms and the profile is rejected.
    serial:
      port: /dev/ttyACM0
      baud: 2000000
      inputs:
        - {signal: cart_position, type: int32}
        - {signal: pendulum_angle, type: int32}
        - {signal: cart_velocity, type: int32}
        - {signal: pendulum_rate, type: int32}
      outputs:
        - {signal: voltage, type: int32}
      stale_cycles: 5
      # The board's frame timeout, sent at open (CONFIG): no valid frame for 120 ms (the pendulum's
      # 121 ms doubling time, as scan.watchdog.hard_limit) -> outputs zero, driver off, fault bit.
      frame_timeout: 120 ms

controller: lqr
controllers:
  stand-in:
    kind: state-feedback
    summary: "LQR state feedback on motor voltage, stand-in until the seed's controller lands"
    params:
      positions: [cart_position, pendulum_angle]
      references: [0.0, 0.0]
      Q: [10.0, 10.0, 0.0, 0.0]
      R: 0.1
      velocity_filter: 30 Hz
      outputs: [voltage]
      actuation: signed
      fall_angle: 30 deg
  # seed 001's three controllers (docs/seed001.md); Table II: rtctl sim --profile gobilda-cart
  lqr:
    kind: cart-lqr
    summary: "LQR + pre-compensator for r_x = 0.5 m; Q = diag(1000, 1000, 0, 0), R = 1 (the seed's Q/R are not printed)"
    params:
      cart_reference: 0.5 m
      state_weights: [1000.0, 1000.0, 0.0, 0.0]   # Q_11 / R = 1000 as the seed's K_1 = -sqrt(1000) implies
      input_weight: 1.0
  pd:
    kind: dual-pd
    summary: "two summed PDs, e = r - x; Kp1, Kd1 = -50, -200; Kp2, Kd2 = 800, 100 (the seed's -50, -400, 150, 100 are unstable on this plant)"
    params:
      cart_reference: 0.5 m
      cart_proportional_gain: -50.0
      cart_derivative_gain: -200.0
      angle_proportional_gain: 800.0
      angle_derivative_gain: 100.0
      error: reference-minus-measured
  mpc:
    kind: mpc
    summary: "MPC Ts = 1 ms, Ph = 4000, Ch = 10; |u| < 36 V under the 1.5 s rule (hard), |theta| <= 0.05 rad (soft); DAQP"
    params:
      cart_reference: 0.5 m
      sampling_period: 1 ms
      prediction_horizon: 4000
      control_horizon: 10
      move_blocking: uniform
      output_weights: [1.0, 1.0]      # equal weights on x and theta, as the seed
      input_weight: 1.0e-4
      input_limit: 36 V
      follow_limiter: true
      angle_limit: 0.05 rad
      slack_weight: 1.0e4
      constraint_points: 40
      solve_time_budget: 0.5 ms

# What rtctl run's live status line shows (off the scan thread), and what its end-of-run verdict watches.
status:
  - {source: "input:pendulum_angle", label: θ, display_unit: deg, format: "+6.1f"}
  - {source: "input:cart_position", label: x, display_unit: mm, format: "+5.0f"}
  - {source: "output:voltage", label: u, display_unit: V, format: "+6.2f"}
balance: {angle: pendulum_angle, upright: 0 deg, region: 30 deg, position: cart_position}

# Operator access while rtctl run runs (docs/hmi-log.md; rtctl hmi map --profile gobilda-cart [--controller C]).
# Input registers (FC 4) for what an operator watches; the one online parameter seed 001's controllers share is
# the cart reference r_x (a holding register), bounded to twice the seed's 0.5 m step.
hmi:
  bind: 127.0.0.1
  port: 5022                    # cp1h-cart 5020, quanser-rip 5021, gobilda-cart 5022: all three can run at once
  registers:
    - {address: 0, name: state, source: "status:state", type: uint16}             # 0 configured, 1 active, 2 stopped, 3 fault
    - {address: 1, name: fault, source: "status:fault", type: uint16}
    - {address: 2, name: cycle, source: "status:cycle", type: uint32}
    - {address: 4, name: scan_time, source: "status:time", type: float32, unit: s}
    - {address: 6, name: cart_position, source: "input:cart_position", type: float32, unit: m}
    - {address: 8, name: pendulum_angle, source: "input:pendulum_angle", type: float32, unit: rad}   # 0 upright
    - {address: 10, name: cart_velocity, source: "input:cart_velocity", type: float32, unit: m/s}
    - {address: 12, name: pendulum_rate, source: "input:pendulum_rate", type: float32, unit: rad/s}
    - {address: 14, name: voltage, source: "output:voltage", type: float32, unit: V}              # after the 12 V / 1.5 s / 36 V rule
    - {address: 16, name: voltage_command, source: "trace:voltage_command", type: float32, unit: V, controllers: &seed001 [lqr, pd, mpc]}   # before it
    - {address: 18, name: wake_max, source: "stats:latency.max", type: uint32, unit: s, scale: 1 us}
    - {address: 20, name: cycle_max, source: "stats:cycle.max", type: uint32, unit: s, scale: 1 us}
    - {address: 22, name: overruns, source: "stats:overruns", type: uint32}
    - {address: 24, name: io_bad_cycles, source: "stats:io_bad_cycles", type: uint32}
    - {address: 26, name: qp_iterations, source: "trace:qp_iterations", type: uint16, controllers: [mpc]}
    - {address: 27, name: slack, source: "trace:slack", type: float32, unit: rad, controllers: [mpc]}           # soft |θ| limit's slack
    - {address: 100, name: cart_reference, source: "param:cart_reference", type: float32, unit: m, writable: true, minimum: -1 m, maximum: 1 m, controllers: *seed001}
