# Seed 000's cart-pole: Omron CP1H PLC, R88D-KP pulse-train servo, belt-driven cart.
# Masses and lengths from seed 000 Table I; drive and sensor figures are assumptions,
# documented in rtctl/machines/cp1h_cart/servo_cart_pole.py.
name: cp1h-cart
description: Seed 000 cart-pole, CP1H pulse train to an R88D-KP servo, 10 ms PID(190) scan
source: "seed 000 (Omron CP1H + R88D-KP cart-pole), Table I; drive figures assumed"
machine: cp1h-cart

scan:
  period: 10 ms                 # PID(190)'s smallest sampling period
  watchdog:
    # The upright pendulum's unstable pole doubles an uncontrolled error in 90 ms: one cycle
    # ending later than that after its release is a fault, and so are 5 consecutive overruns.
    sensitivity: 5
    hard_limit: 90 ms

plant:
  model: servo-cart-pole
  params:
    cart_mass: 450 g            # Table I, cart mass
    cart_length: 300 mm         # Table I, cart length
    rail_length: 500 mm         # Table I, support length
    travel_half_range: 250 mm   # the 500 mm support read as carriage travel (±100 mm if rail − cart)
    pendulum_mass: 156 g        # Table I, pendulum mass
    pendulum_length: 250 mm     # Table I, pendulum length
    pendulum_com_distance: 125 mm   # uniform rod: L / 2 (assumption)
    pendulum_inertia: 8.125e-4  # kg*m^2, uniform rod m L^2 / 12 about the centre (assumption)
    cart_friction: 0.1          # kg/s, γ of eq. (17a) (not in the seed; assumption)
    pivot_damping: 0.0          # N*m*s/rad (not in the seed)
    gravity: 9.81               # m/s^2
    # The pulse -> motion chain (docs/plc-flow.md, "Drive scaling"): the seed gives none of it.
    pulses_per_rev: 1000        # Pn008 (R88D-KP range 1..1048576): 40 um/pulse, the seed's 9,500 Hz = 0.38 m/s
    travel_per_rev: 40 mm       # GT2 20-tooth belt pulley (assumption)
    motor_speed_limit: 3000 rpm # R88M-K 100 W rated speed: the cart never exceeds 2 m/s
    drive_time_constant: 5 ms   # velocity-loop response (assumption)
    force_limit: 150            # N, ~0.95 N*m peak torque / 6.37 mm pulley radius (assumption)
  initial:
    pendulum_angle: 180 deg     # hanging at rest: the default flow swings it up, catches and balances it
  max_step: 1 ms

io:
  fault:
    # A lost link is retried every 20 ms, backing off to 40 ms: without control the pendulum's error doubles
    # in 90 ms, so after the link returns the runtime must be back within a few of those; the default
    # back-off (50 ms to 2 s) would leave it blind for far longer.  50 bad cycles (0.5 s) are a fault.
    hold_cycles: 3
    fault_cycles: 50
    reconnect_min: 20 ms
    reconnect_max: 40 ms
  backend: sim
  inputs:
    - name: cart_position
      unit: m
      # servo encoder output divided to 2500 pulses/rev, x4 in the high-speed counter:
      # 10000 counts/rev over 40 mm = 250000 counts/m; 2^31 counts = 8589.934592 m
      scaling: {raw: [-2147483648, 2147483648], eng: [-8589.934592, 8589.934592]}
    - name: pendulum_angle
      unit: rad
      # potentiometer on a 12-bit input word, 000-FFF over the full turn (seed 000 Fig. 5)
      scaling: {raw: [0, 4095], eng: [-180 deg, 180 deg]}
    - name: end_stop
      unit: "1"
  outputs:
    - name: pulse_frequency
      unit: Hz
      scaling: {raw: [0, 100000], eng: [0, 100000]}   # CP1H pulse output 0/1: up to 100 kHz
      limits: [0, 100000]
      safe: 0
    - name: direction
      unit: "1"
      # 1 = toward negative x
      scaling: {raw: [0, 1], eng: [0, 1]}
      limits: [0, 1]
      safe: 0

  links:
    # The drive and counters as a Modbus slave (rtctl run --io modbus-tcp://HOST:PORT), one FC23
    # transaction per scan: holding registers 0-5 read, 10-13 written.
    modbus-tcp:
      inputs:
        - {signal: cart_position, address: 0, type: int32, word_order: little}   # CP1H high-speed counter: low word first
        - {signal: pendulum_angle, address: 2, type: uint16}
        - {signal: end_stop, address: 3, type: uint16}
      status_word: {address: 4, fault_mask: 0x0008}
      counter: 5                    # sample counter: stale after stale_cycles scans unchanged
      outputs:
        - {signal: pulse_frequency, address: 10, type: uint32, word_order: little}
        - {signal: direction, address: 12, type: uint16}
      control_word: {address: 13, enable: 0x000F, disable: 0x0006}
      # The drive's own watchdog (its communication-timeout parameter), written at connect: no valid
      # request for 90 ms (the pendulum's doubling time, as scan.watchdog.hard_limit) -> outputs to
      # zero, disabled, fault bit; a fault reset (0x0080) before the next enable clears it.
      comm_timeout: {address: 20, time: 90 ms}
      stale_cycles: 5
    modbus-rtu:
      inputs:
        - {signal: cart_position, address: 0, type: int32, word_order: little}   # CP1H high-speed counter: low word first
        - {signal: pendulum_angle, address: 2, type: uint16}
        - {signal: end_stop, address: 3, type: uint16}
      status_word: {address: 4, fault_mask: 0x0008}
      counter: 5                    # sample counter: stale after stale_cycles scans unchanged
      outputs:
        - {signal: pulse_frequency, address: 10, type: uint32, word_order: little}
        - {signal: direction, address: 12, type: uint16}
      control_word: {address: 13, enable: 0x000F, disable: 0x0006}
      # The drive's own watchdog (its communication-timeout parameter), written at connect: no valid
      # request for 90 ms (the pendulum's doubling time, as scan.watchdog.hard_limit) -> outputs to
      # zero, disabled, fault bit; a fault reset (0x0080) before the next enable clears it.
      comm_timeout: {address: 20, time: 90 ms}
      stale_cycles: 5
      baud: 115200
      io_budget: 0.8                # FC23 at 115200 baud needs ~7.6 ms of the 10 ms scan
hmi:
  # Operator access while rtctl run runs (--no-hmi: off).  The words marked `controllers:` are served only while
  # that program runs (the default flow's PID(190) blocks and swing-up rungs); the rest with any.  CX-Programmer style:
  # the PID(190) words of the inverted region's two blocks, each block's P / Tik / Tdk one group (written
  # together, checked as the instruction checks them), and the swing-up rungs' constants of the pendulum region.
  bind: 127.0.0.1
  port: 5502                    # not 5020, the port the docs give the field-I/O Modbus slave
  registers:
    - {address: 0,  name: state,           source: "status:state", type: uint16}   # 0 configured, 1 active, 2 stopped, 3 fault
    - {address: 1,  name: fault,           source: "status:fault", type: uint16}
    - {address: 2,  name: cycle,           source: "status:cycle", type: uint32}
    - {address: 4,  name: region,          source: "trace:region", type: uint16, controllers: [plc-flow, plc-flow-seed]}   # 0 pendulum, 1 inverted
    - {address: 5,  name: pendulum_angle,  source: "input:pendulum_angle", type: int16, unit: rad, scale: 0.01 deg}
    - {address: 6,  name: cart_position,   source: "input:cart_position", type: int16, unit: m, scale: 0.1 mm}
    - {address: 7,  name: pulse_frequency, source: "output:pulse_frequency", type: uint32, unit: Hz}
    - {address: 9,  name: direction,       source: "output:direction", type: uint16}  # 1 = toward -x
    - {address: 10, name: cart_speed,      source: "trace:cart_speed", type: float32, unit: m/s, controllers: [plc-flow]}
    - {address: 12, name: transitions,     source: "trace:transitions", type: uint16, controllers: [plc-flow, plc-flow-seed]}
    - {address: 13, name: latency_max,     source: "stats:latency.max", type: uint32, unit: s, scale: 1 us}
    - {address: 15, name: overruns,        source: "stats:overruns", type: uint16}
    # inverted region, angle PID(190): C = SV, C+1 = P, C+2 = Tik, C+3 = Tdk, C+4 = sampling period
    # SV (C): the set point in engineering units through the loop's PV scaling, on the same word as before
    # (0 = -180 deg .. 65535 = +180 deg), writable only in the range the machine holds (docs/plc-flow.md, "Set points"):
    # an angle SV off upright holds the cart 6.9 m/rad off its SV and steps of 0.1 deg with cart SV steps ran it into
    # the travel guard in simulation; +-0.05 deg (a zero trim, the sensor's count is 0.088 deg) held in every sequence.
    - {address: 100, name: angle_SV,  source: "param:setpoint.angle", type: uint16, unit: rad, scale: 0.00549324788281 deg, offset: -180 deg, writable: true, minimum: -0.05 deg, maximum: 0.05 deg, max_step: 0.1 deg, within: balance, controllers: [plc-flow]}
    - {address: 101, name: angle_P,   source: "param:angle.proportional_band", type: uint16, writable: true, check: pid190-p, group: angle-pid, controllers: [plc-flow]}
    - {address: 102, name: angle_Tik, source: "param:angle.integral_constant", type: uint16, writable: true, check: pid190-ti, group: angle-pid, controllers: [plc-flow]}
    - {address: 103, name: angle_Tdk, source: "param:angle.derivative_constant", type: uint16, writable: true, check: pid190-td, group: angle-pid, controllers: [plc-flow]}
    - {address: 104, name: angle_period, source: "param:angle.sampling_period", type: uint16, controllers: [plc-flow]}
    # inverted region, cart PID(190), the same words; SV 0 = -250 mm .. 65535 = +250 mm, writable inside +-100 mm
    - {address: 110, name: cart_SV,   source: "param:setpoint.cart", type: uint16, unit: m, scale: 0.00762951094835 mm, offset: -250 mm, writable: true, minimum: -100 mm, maximum: 100 mm, max_step: 50 mm, within: "travel:cart_position", controllers: [plc-flow]}
    - {address: 111, name: cart_P,    source: "param:cart.proportional_band", type: uint16, writable: true, check: pid190-p, group: cart-pid, controllers: [plc-flow]}
    - {address: 112, name: cart_Tik,  source: "param:cart.integral_constant", type: uint16, writable: true, check: pid190-ti, group: cart-pid, controllers: [plc-flow]}
    - {address: 113, name: cart_Tdk,  source: "param:cart.derivative_constant", type: uint16, writable: true, check: pid190-td, group: cart-pid, controllers: [plc-flow]}
    - {address: 114, name: cart_period, source: "param:cart.sampling_period", type: uint16, controllers: [plc-flow]}
    # pendulum region, swing-up rungs (floating-point words)
    - {address: 120, name: swing_gain,   source: "param:swing.gain", type: float32, writable: true, minimum: 0, maximum: 10, controllers: [plc-flow]}
    - {address: 122, name: swing_accel,  source: "param:swing.accel_limit", type: float32, unit: m/s^2, writable: true, minimum: 0, maximum: 10, controllers: [plc-flow]}
    - {address: 124, name: swing_target, source: "param:swing.target", type: float32, writable: true, minimum: -20, maximum: 20, controllers: [plc-flow]}
    # read-only, the identification rung (docs/plc-flow.md): the ω0 the energy rung uses (the profile's pendulum_frequency
    # until the estimate is trusted), and 1 once it is the rod's own estimate
    - {address: 16, name: pendulum_frequency, source: "trace:omega0", type: float32, unit: rad/s, controllers: [plc-flow]}
    - {address: 18, name: omega0_trusted,  source: "trace:omega0_trusted", type: uint16, controllers: [plc-flow]}
# The braking-distance travel guard of the cart (rtctl/blocks/travel_guard.py, used by plc-flow): it trips when
# |x| + v*t_r + v^2/(2 a) reaches the limit (v from the encoder's difference per scan, unfiltered: one 4 um count
# in 10 ms is 0.4 mm/s), brakes the speed command to 0 at a, then faults.  From the drive's 2 m/s that is 70 mm
# before the limit, so the cart stops inside 240 mm, 10 mm before the end stops.
travel:
  - position: cart_position
    limit: 240 mm
    deceleration: 50 m/s^2      # R88D-KP: 150 N force limit on 0.606 kg (cart + pendulum) is 248 m/s^2; a fifth of it
    reaction_time: 15 ms        # one 10 ms scan + the drive's 5 ms velocity loop
controller: plc-flow
controllers:
  plc-flow:
    kind: plc-flow
    summary: "seed 000 flow for a finite rail: zoning, swing-up rungs, angle + cart PID(190) summed, pulse + direction"
    params:
      travel_per_pulse: 40 um       # 40 mm pulley / Pn008 = 1000 (checked against the plant at build)
      pendulum_frequency: 7.672 rad/s   # sqrt(m g l / J), Table I rod: for the energy rung
      frequency_max: 50 kHz         # 2 m/s, the motor's rated 3000 r/min; CP1H output 0 allows 100 kHz
      positive_direction_bit: 0     # the servo-cart-pole drives toward -x on direction = 1
      travel_limit: 240 mm          # fault 10 mm before the end stops (±250 mm)
      # rtctl design --profile cp1h-cart, "two-loop design": LQR on [x, dx, theta, dtheta] for the cart
      # acceleration, Q = diag(30, 30, 1, 0.01), R = 1, integrated once into a PI on theta + a PI on x
      # each block's MV reaches 2 x 2 m/s at full deviation, the sum rung limits the total to 2 m/s (docs/plc-flow.md,
      # "Push recovery"): two blocks pulling apart near the rail no longer pin each other at 0 m/s
      block_span: 2
      angle:                        # Kp = 4.932 m/s/rad, Ti = 0.1303 s -> P = 258, Tik = 13
        proportional_gain: 3.873
        integral_time: 130 ms
        operation: forward
      cart:                         # Kp = 7.829 m/s/m, Ti = 1.429 s -> P = 2044, Tik = 143
        proportional_gain: 0.48935
        integral_time: 1.43 s
        operation: forward
      swing:                        # energy rungs (docs/plc-flow.md): chosen on the nominal rod and lengths 0.8-1.2
        gain: 0.5                   # (m/s^2) per (rad^2/s^2) of missing energy
        accel_limit: 3 m/s^2
        centring: 16                # 1/s^2, cart position on the acceleration
        damping: 2                  # 1/s, cart speed on the acceleration
        target: 3                   # rad^2/s^2 above the upright energy: arrive with a little to spare
        rate_filter: 10 ms
      identify:                     # omega0^2 online (docs/plc-flow.md, "The identification rung"): least squares on
        filter_time: 10 ms          # theta'' = w0^2 (sin theta - cos theta x''/g), phi and y through two 10 ms lags each
        excitation: 10              # the estimate replaces pendulum_frequency^2 once sum(phi^2) >= 10 ...
        bounds: [0.5, 2]            # ... and while it is within 0.5-2 x the nominal (rods 0.5-2 x the nominal length)
  plc-flow-seed:
    kind: plc-flow-fig5
    summary: "seed 000 Fig. 5 as printed: zoning |θ| < 45°, PID(190) per region with the seed's gains, pulse + direction"
    params:
      positive_direction_bit: 0   # the servo-cart-pole drives toward -x on direction = 1
      travel_limit: 240 mm        # fault 10 mm before the end stops (±250 mm)
      pendulum:                   # seed 000 eq. (21), set point 46° (Fig. 6)
        proportional_gain: 10
        integral_time: 0.1 s
        derivative_time: 20 s
        set_value: 46 deg
        operation: reverse        # not stated in the seed; forward damps the swing (measured), reverse pumps
        frequency: [4000 Hz, 9500 Hz]
      inverted:                   # seed 000 eq. (36)
        proportional_gain: 3
        integral_time: 1 s
        derivative_time: 2 s
        set_value: 0 deg
        operation: forward
        frequency: [0 Hz, 7500 Hz]
  lqr-reference:
    kind: state-feedback
    summary: "reference for comparison: LQR state feedback on the signed pulse frequency (not a PLC program)"
    unguarded_travel: [cart_position]   # no TravelGuard in it: only its fall_angle and the drive's end stops act
    params:
      positions: [cart_position, pendulum_angle]
      references: [0.0, 0.0]
      Q: [1.0, 10.0, 0.0, 0.0]  # m^-2, rad^-2, (m/s)^-2, (rad/s)^-2
      R: 1.0e-7                 # Hz^-2: the design input is the signed pulse frequency (40 um/pulse)
      velocity_filter: 30 Hz
      outputs: [pulse_frequency, direction]
      actuation: pulse-direction
      fall_angle: 30 deg

# What rtctl run's live status line shows (off the scan thread), and what its end-of-run verdict watches.
status:
  - {source: "trace:region", names: [pendulum, inverted]}      # the plc-flow's zoning (0 pendulum, 1 inverted)
  - {source: "input:pendulum_angle", label: θ, display_unit: deg, format: "+6.1f"}
  - {source: "input:cart_position", label: x, display_unit: mm, format: "+5.0f"}
  - {source: "output:pulse_frequency", label: f, display_unit: Hz, format: "+6.0f", negative_when: "output:direction"}   # direction 1 = toward -x
  - {source: "trace:omega0", label: ω0, display_unit: rad/s, format: "5.2f"}   # plc-flow's identified pendulum frequency
balance: {angle: pendulum_angle, upright: 0 deg, region: 30 deg, position: cart_position}
