# Seed 002's Quanser rotary inverted pendulum, Table I, 1 kHz loop.
name: quanser-rip
description: Seed 002 Quanser rotary inverted pendulum, motor voltage drive, 1 kHz scan
source: "seed 002 (Quanser RIP, AFO-LQR), Table I"
machine: quanser-rip

scan:
  period: 1 ms
  watchdog:
    # The upright pendulum's unstable pole doubles an uncontrolled error in 68 ms: one cycle
    # ending later than that after its release is a fault, and so are 20 consecutive overruns.
    sensitivity: 20
    hard_limit: 70 ms

plant:
  model: rotary-pendulum
  params:
    motor_resistance: 3.30      # Table I, R_m
    motor_inductance: 47.0 mH   # Table I, L_m (neglected by the model, as in eqs. 5-6)
    torque_constant: 0.028      # N*m/A, Table I, K_t
    back_emf_constant: 0.028    # V*s/rad, Table I, K_m
    arm_inertia: 0.000123       # kg*m^2, Table I, J_e
    arm_length: 0.083           # m, Table I, r
    arm_mass: 0.028             # kg, Table I, M_arm (inside J_e)
    pendulum_mass: 0.027        # kg, Table I, M_p
    pendulum_com_distance: 0.153  # m, Table I, l_p
    pendulum_length: 0.191      # m, Table I, L_p
    pendulum_inertia: 0.00011   # kg*m^2, Table I, J_p (about the centre of mass)
    gravity: 9.810              # m/s^2, Table I, g
    arm_damping: 0.0            # not in the seed
    pendulum_damping: 0.0       # not in the seed
  initial:
    pendulum_angle: 3 deg       # state angle, 0 upright: 3 deg from upright
  max_step: 1 ms

io:
  fault:
    # A lost link is retried every 5 ms, backing off to 20 ms: without control the pendulum's error doubles
    # in 68 ms, so after the link returns the runtime must be back within a few of those; the default
    # back-off (50 ms to 2 s) would leave it blind for far longer.  50 bad cycles (50 ms) are a fault.
    hold_cycles: 3
    fault_cycles: 50
    reconnect_min: 5 ms
    reconnect_max: 20 ms
  # Seed 002 receives the encoder data "serially at a baud rate of 9600 bps": about 1 ms
  # per byte, so its 1 kHz loop cannot have run over that link. The sim backend runs here;
  # a field link for 1 kHz needs CAN or a local DAQ.
  backend: sim
  inputs:
    # SRV02 and ROTPEN encoders: 1024 lines, x4 = 4096 counts/rev, 32-bit counters
    - name: arm_angle
      unit: rad
      scaling: {raw: [-2147483648, 2147483648], eng: [-524288 rev, 524288 rev]}
    - name: pendulum_angle
      unit: rad                 # seed 002 convention: 0 hanging, π upright, unwrapped
      scaling: {raw: [-2147483648, 2147483648], eng: [-524288 rev, 524288 rev]}
  outputs:
    - name: voltage
      unit: V
      # signed 16-bit DAC word, ±32767 over ±10 V, into a ×3 linear amplifier (Quanser
      # VoltPAQ-X1 at gain 3): ±30 V at the motor, 0.92 mV per count (assumption)
      scaling: {raw: [-32767, 32767], eng: [-30 V, 30 V]}
      limits: [-18 V, 18 V]     # seed 002's saturation function
      safe: 0 V

  links:
    # A CiA 402 drive with the two encoders on its TPDOs (rtctl run --io can://socketcand/HOST:PORT/can0,
    # or can://socketcan/can0 on a Pi).  Counts and DAC words are the raw values of the channels above.
    can:
      interface: socketcan
      channel: can0
      bitrate: 1000000
      node_id: 1
      rpdo:
        - number: 1
          fields: [{signal: controlword, type: uint16}, {signal: voltage, type: int16}]
      tpdo:
        - number: 1
          fields: [{signal: statusword, type: uint16}, {signal: arm_angle, type: int32}]
        - number: 2
          fields: [{signal: pendulum_angle, type: int32}]
      heartbeat_timeout: 250 ms
      # The drive's heartbeat consumer (0x1016:01, set by SDO at open) watches the runtime's heartbeat
      # (sent every 10 ms from the scan): 70 ms without one (the pendulum's 68 ms doubling time, as
      # scan.watchdog.hard_limit) -> the drive's fault reaction (outputs zero, FAULT, EMCY 0x8130).
      heartbeat_consumer: 70 ms
      heartbeat_period: 10 ms
      host_latency: 200 us          # socketcan on a Pi; over socketcand (TCP) expect ~0.25 ms median
      io_budget: 0.7

controller: lqr
controllers:
  stand-in:
    kind: state-feedback
    summary: "LQR from seed 002's M and S, stand-in until the seed's controller lands"
    params:
      positions: [arm_angle, pendulum_angle]
      references: [0.0, 180 deg]  # measured convention: upright is π
      Q: [32.8, 52.2, 6.1, 2.5]   # seed 002 M = diag(q_α, q_θ, q_α̇, q_θ̇)
      R: 1.02                     # seed 002 S
      velocity_filter: 30 Hz
      outputs: [voltage]
      actuation: signed
      fall_angle: 30 deg

  # Seed 002's controllers (rtctl.control.folqr). Gains: the printed K, which does not follow
  # exactly from the printed M, S (rtctl design shows both); the *-riccati entry uses M, S.
  lqr:
    kind: lqr
    summary: "seed 002 LQR, printed K = [-6.21, 130.56, -4.22, 17.83], Kalman rates"
    params:
      gain_source: given
      gain: [-6.21, 130.56, -4.22, 17.83]
      state_weights: [32.8, 52.2, 6.1, 2.5]
      input_weight: 1.02
      voltage_limit: 18 V
  lqr-riccati:
    kind: lqr
    summary: "seed 002 LQR with K from M = diag(32.8, 52.2, 6.1, 2.5), S = 1.02 by Riccati"
    params:
      gain_source: riccati
      state_weights: [32.8, 52.2, 6.1, 2.5]
      input_weight: 1.02
  fo-lqr:
    kind: fo-lqr
    summary: "seed 002 FO-LQR eq. (23): D^0.755 on alpha, D^0.782 on theta, Oustaloup N = 5 on [1e-2, 1e2] rad/s"
    params:
      gain_source: given
      gain: [-6.21, 130.56, -4.22, 17.83]
      arm_order: 0.755
      pendulum_order: 0.782
      oustaloup_n: 5
      oustaloup_low: 0.01 rad/s
      oustaloup_high: 100 rad/s
      oustaloup_variant: seed
  afo-lqr:
    kind: afo-lqr
    summary: "seed 002 AFO-LQR eqs. (27)-(31), literal: e in rad, sign of the Kalman rate, no dead band"
    params:
      gain_source: given
      gain: [-6.21, 130.56, -4.22, 17.83]
      arm_order_rate: 0.082
      pendulum_order_rate: 0.215
      error_unit: rad
      rate_dead_band: 0 rad/s
      oustaloup_n: 5
      oustaloup_variant: seed
      pivot_order: 0.0
  afo-lqr-deg:
    kind: afo-lqr
    summary: "seed 002 AFO-LQR with e in degrees in g = e^3 sign(e') (named departure: the unit of its tables)"
    params:
      gain_source: given
      gain: [-6.21, 130.56, -4.22, 17.83]
      error_unit: deg

# What rtctl run's live status line shows (off the scan thread), and what its end-of-run verdict watches.
status:
  - {source: "trace:mode", names: [swing-up, balance, fallen]}  # seed 002 balancers' mode
  - {source: "input:pendulum_angle", label: θ, display_unit: deg, format: "+6.1f", reference: 180 deg, wrap: true}   # from upright
  - {source: "input:arm_angle", label: α, display_unit: deg, format: "+6.1f"}
  - {source: "output:voltage", label: u, display_unit: V, format: "+6.2f"}
balance: {angle: pendulum_angle, upright: 180 deg, region: 30 deg, position: arm_angle}

# Operator access while rtctl run runs (docs/hmi-log.md; rtctl hmi map --profile quanser-rip [--controller C]).
# Input registers (FC 4) for what an operator watches, holding registers (FC 3/6/16/23) for the online parameters
# of seed 002's balancers, one group per block: a group is written in one request and applied in one cycle.
# Gain ranges keep each gain's sign (a flipped sign cannot balance) and allow about 4x the seed's magnitude.
hmi:
  bind: 127.0.0.1
  port: 5021                    # cp1h-cart 5020, quanser-rip 5021, gobilda-cart 5022: all three can run at once
  registers:
    - {address: 0, name: state, source: "status:state", type: uint16}             # 0 configured, 1 active, 2 stopped, 3 fault
    - {address: 1, name: fault, source: "status:fault", type: uint16}
    - {address: 2, name: cycle, source: "status:cycle", type: uint32}
    - {address: 4, name: scan_time, source: "status:time", type: float32, unit: s}
    - {address: 6, name: pendulum_angle, source: "input:pendulum_angle", type: float32, unit: rad}   # 0 hanging, π upright
    - {address: 8, name: arm_angle, source: "input:arm_angle", type: float32, unit: rad}
    - {address: 10, name: voltage, source: "output:voltage", type: float32, unit: V}
    - {address: 12, name: wake_max, source: "stats:latency.max", type: uint32, unit: s, scale: 1 us}
    - {address: 14, name: cycle_max, source: "stats:cycle.max", type: uint32, unit: s, scale: 1 us}
    - {address: 16, name: overruns, source: "stats:overruns", type: uint32}
    - {address: 18, name: io_bad_cycles, source: "stats:io_bad_cycles", type: uint32}
    - {address: 20, name: mode, source: "trace:mode", type: uint16, controllers: &balancers [lqr, lqr-riccati, fo-lqr, afo-lqr, afo-lqr-deg]}   # 0 swing-up, 1 balance, 2 fallen
    - {address: 21, name: beta, source: "trace:beta", type: float32, controllers: *balancers}     # arm order β in use
    - {address: 23, name: gamma, source: "trace:gamma", type: float32, controllers: *balancers}   # pendulum order γ in use
    # u = -K e: the four gains, one group
    - {address: 100, name: k_arm, source: "param:k_arm", type: float32, writable: true, minimum: -25, maximum: 0, group: gain, controllers: *balancers}
    - {address: 102, name: k_pendulum, source: "param:k_pendulum", type: float32, writable: true, minimum: 0, maximum: 500, group: gain, controllers: *balancers}
    - {address: 104, name: k_arm_rate, source: "param:k_arm_rate", type: float32, writable: true, minimum: -20, maximum: 0, group: gain, controllers: *balancers}
    - {address: 106, name: k_pendulum_rate, source: "param:k_pendulum_rate", type: float32, writable: true, minimum: 0, maximum: 75, group: gain, controllers: *balancers}
    - {address: 108, name: voltage_limit, source: "param:voltage_limit", type: float32, unit: V, writable: true, minimum: 0.5 V, maximum: 18 V, controllers: *balancers}
    # FO-LQR: the fractional orders β (arm) and γ (pendulum), one group
    - {address: 110, name: arm_order, source: "param:arm_order", type: float32, writable: true, minimum: -1, maximum: 1, group: orders, controllers: [fo-lqr]}
    - {address: 112, name: pendulum_order, source: "param:pendulum_order", type: float32, writable: true, minimum: -1, maximum: 1, group: orders, controllers: [fo-lqr]}
    # AFO-LQR: the adaptation rates of eqs. (27)-(31) and the dead band on sign(ė), one group
    - {address: 120, name: arm_order_rate, source: "param:arm_order_rate", type: float32, writable: true, minimum: 0, maximum: 10, group: adaptation, controllers: &adaptive [afo-lqr, afo-lqr-deg]}
    - {address: 122, name: pendulum_order_rate, source: "param:pendulum_order_rate", type: float32, writable: true, minimum: 0, maximum: 10, group: adaptation, controllers: *adaptive}
    - {address: 124, name: rate_dead_band, source: "param:rate_dead_band", type: float32, unit: rad/s, writable: true, minimum: 0, maximum: 10, group: adaptation, controllers: *adaptive}
