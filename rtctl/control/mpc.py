"""Seed 001's model predictive controller (eq. 24) as a small dense QP solved each scan.

Formulation (all of it built once, in :func:`design`, before the loop)
--------------------------------------------------------------------
* Prediction model: the plant's ``linear_model()`` discretised with a zero-order
  hold at ``sampling_period`` ``Ts`` (the scan period), ``e_{k+1} = Ad e_k + Bd u_k``
  in the error ``e = x - x_s(r)`` from the equilibrium for the reference
  (``x_s = [r_x, 0, 0, 0]``, ``u_s = 0`` for this plant).
* Cost: the seed's output-tracking objective with equal output weights, as a time
  integral ``Ts Σ (w_x e_x² + w_θ θ² + w_u (u - u_s)²)`` over the prediction
  horizon ``Ph``, closed by the terminal weight ``P`` of the discrete Riccati
  equation, plus ``ρ ε²`` for the slack of the soft angle limits.
* Decision variables, closed-loop paradigm (Rossiter): the predicted input is
  ``u_k = u_s - K e_k + c_k`` with ``K`` the LQR gain of that same cost, and the
  ``Ch`` free moves (``control_horizon``) are the perturbations ``c``, blocked over
  the horizon.  Because ``K`` and ``P`` solve the Riccati equation, the cost is
  exactly ``e_0ᵀ P e_0 + Σ_k c_kᵀ (R + Bdᵀ P Bd) c_k``: the Hessian is diagonal,
  the linear term is zero, and the 4000-step prediction of an open-loop unstable
  plant never enters the Hessian (an open-loop condensed Hessian over 4 s grows
  like e^(2·5.7·4) ≈ 1e20 and cannot be factorised in double precision).  The
  unconstrained optimum is ``c = 0``: the LQR law.  The QP only acts when the
  predicted inputs or angles would leave their limits.
* Constraints, kept at a subset of prediction steps (the reduction): the hard
  input limits and the soft angle limits ``|θ_k| ≤ θ_max + ε`` are imposed at
  ``constraint_points`` steps spaced quadratically over the horizon (dense near
  the present, where the plan is applied) plus the first step of every move
  block.  Between those steps the prediction is not checked: a violation there
  is possible but bounded by the plant's bandwidth (the pendulum's time constant
  is 175 ms; the points are 3-18 ms apart in the first 50 ms and ≤ 200 ms apart
  at the end of a 4 s horizon).  The cost of the reduction is that the plan may
  violate a limit between points; the applied input is always clamped to the
  step-0 bound and the limits stage enforces the saturation rule anyway.
* Input limits follow the saturation rule of the output channel's ``limiter``
  (``follow_limiter``): ``±input_limit`` (below the 36 V cap) for the predicted
  steps the remaining 1.5 s allowance covers, ±12 V after it and whenever the
  allowance is spent.  The controller tracks the allowance with its own
  :class:`~rtctl.scaling.limits.OvervoltageLimiter` fed with its commands, the
  same rule the limits stage applies.

Per scan: one (rows × 4) product for the free response, then either the fast
path (``c = 0`` is feasible, hence optimal: no solver call) or one warm-started
DAQP solve on a workspace set up before the loop.  A solve that fails
(infeasible, iteration or time limit) falls back to the shifted previous plan
(the perturbation the last good plan had for this step, around the LQR law),
clamped to the input bound; failures are counted in ``status()`` and ``trace``.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from rtctl.blocks.selection import limit
from rtctl.control.cart_lqr import STATE_CHANNELS, plant_linear_model
from rtctl.control.cart_reference import CartReferenceProgram
from rtctl.errors import ConfigError
from rtctl.image import ProcessImage
from rtctl.profile.fields import number, option, quantity

#: stay this far below the absolute maximum: reaching it trips the saturation rule, V
PEAK_MARGIN = 0.01
#: 'infinite' bound for DAQP
_FREE = 1e30
#: estimated cost model for the size check: fixed Python/DAQP call overhead, s, and s per flop
_CALL_OVERHEAD = 40e-6
_SECONDS_PER_FLOP = 2e-9


@dataclass(frozen=True)
class Params:
    cart_reference: float = quantity("m", 0.5, doc="cart position reference r_x")
    sampling_period: float = quantity("s", 1e-3, minimum=1e-4, maximum=1.0,
                                      doc="Ts of the prediction model; must equal the scan period")
    prediction_horizon: int = number(4000, minimum=1, doc="Ph, prediction steps")
    control_horizon: int = number(10, minimum=1, doc="Ch, free moves")
    move_blocking: Literal["uniform", "leading"] = option(
        "uniform", doc="uniform: Ch equal blocks over Ph; leading: one step each, the last held (MATLAB)")
    output_weights: tuple[float, float] = quantity("1", (1.0, 1.0),
                                                   doc="w_x [1/(m^2 s)], w_θ [1/(rad^2 s)]; seed: equal")
    input_weight: float = quantity("1", 1e-4, minimum=0.0, exclusive_minimum=True, doc="w_u, 1/(V^2 s)")
    input_limit: float = quantity("V", 36.0, minimum=0.0, exclusive_minimum=True,
                                  doc="hard |u| bound (seed: 36 V)")
    follow_limiter: bool = option(True, doc="bounds follow the output channel's saturation rule")
    angle_limit: float = quantity("rad", 0.05, minimum=0.0, exclusive_minimum=True, doc="soft |θ| bound")
    slack_weight: float = quantity("1", 1e4, minimum=0.0, exclusive_minimum=True, doc="ρ, 1/rad^2")
    constraint_points: int = number(40, minimum=1, doc="prediction steps at which limits are imposed")
    solve_time_budget: float = quantity("s", 5e-4, minimum=1e-6, doc="solver time limit; beyond it: fallback")
    max_iterations: int = number(200, minimum=1, doc="solver iteration limit; beyond it: fallback")
    states: tuple[str, str, str, str] = option(STATE_CHANNELS, doc="input channels of x, θ, ẋ, θ̇")
    output: str = option("voltage", doc="output channel of the motor voltage")


@dataclass(frozen=True)
class MpcDesign:
    """Everything the scan needs, precomputed; arrays are read-only in the loop."""

    gain: np.ndarray            # K (1 x n)
    target_state: np.ndarray    # x_s per metre of reference (n)
    target_input: float         # u_s per metre of reference
    hessian_diagonal: np.ndarray  # (Ch + 1), DAQP's 0.5 z'Hz convention
    block_starts: np.ndarray    # first step of each move block (Ch)
    block_of_step: np.ndarray   # move block of each step (Ph)
    input_steps: np.ndarray     # steps with input constraints
    angle_steps: np.ndarray     # steps with angle constraints
    input_rows: np.ndarray      # (n_u x Ch) effect of the moves on u at input_steps
    input_free: np.ndarray      # (n_u x n) effect of e_0 on u - u_s at input_steps
    angle_rows: np.ndarray      # (n_θ x Ch)
    angle_free: np.ndarray      # (n_θ x n)
    closed_loop_poles: np.ndarray
    estimated_solve_time: float

    @property
    def rows(self) -> int:
        return len(self.input_steps) + 2 * len(self.angle_steps)


def discretise(A: np.ndarray, B: np.ndarray, Ts: float) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order-hold ``(Ad, Bd)`` by the matrix exponential of ``[[A, B], [0, 0]] Ts``."""
    import scipy.linalg

    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n] = A
    M[:n, n:] = B
    E = scipy.linalg.expm(M * Ts)
    return E[:n, :n], E[:n, n:]


def constraint_steps(horizon: int, points: int, first: int) -> np.ndarray:
    """``points`` steps in ``[first, horizon - 1 + first]`` spaced quadratically (dense early)."""
    last = horizon - 1 + first
    steps = {first}
    for i in range(1, points):
        steps.add(first + int(round((last - first) * (i / (points - 1)) ** 2)))
    return np.array(sorted(steps), dtype=int)


def blocks(horizon: int, moves: int, blocking: str) -> np.ndarray:
    """First prediction step of each of the ``moves`` blocks."""
    if blocking == "leading":
        return np.arange(moves, dtype=int)
    return np.array([int(round(j * horizon / moves)) for j in range(moves)], dtype=int)


def estimate_solve_time(rows: int, variables: int) -> float:
    """Rough worst-case seconds per scan: call overhead + free response + one dense
    active-set pass per variable (``rows * variables`` flops each, ``variables`` passes)."""
    flops = 8 * rows + 2 * rows * variables * variables + variables ** 3
    return _CALL_OVERHEAD + flops * _SECONDS_PER_FLOP


def design(params: Params, A: np.ndarray, B: np.ndarray, scan_period: float | None = None) -> MpcDesign:
    """Build the prediction, cost and constraint matrices; ConfigError for an unusable set-up."""
    from rtctl.design.lqr import controllability_rank, dlqr

    Ph, Ch, Ts = int(params.prediction_horizon), int(params.control_horizon), float(params.sampling_period)
    if scan_period is not None and abs(scan_period - Ts) > 1e-12:
        raise ConfigError(f"mpc: sampling_period {Ts} s must equal scan.period {scan_period} s "
                          f"(the QP is solved every scan)")
    if Ch > Ph:
        raise ConfigError(f"mpc: control_horizon must be <= prediction_horizon, got {Ch} > {Ph}")
    if Ph * 16 > 5e7:
        raise ConfigError(f"mpc: prediction_horizon {Ph} too large to precompute (limit 3,125,000 steps)")
    n = A.shape[0]
    if controllability_rank(A, B) < n:
        raise ConfigError("mpc: the plant's linear model is not controllable")
    n_points = min(params.constraint_points, Ph)
    starts = blocks(Ph, Ch, params.move_blocking)
    input_steps = np.union1d(constraint_steps(Ph, n_points, 0), starts)
    angle_steps = constraint_steps(Ph, n_points, 1)
    rows = len(input_steps) + 2 * len(angle_steps)
    estimate = estimate_solve_time(rows, Ch + 1)
    budget = params.solve_time_budget
    if scan_period is not None and budget >= scan_period:
        raise ConfigError(f"mpc: solve_time_budget {budget} s must be shorter than scan.period {scan_period} s")
    if estimate > budget:
        raise ConfigError(f"mpc: {rows} constraint rows x {Ch + 1} variables is estimated at "
                          f"{estimate * 1e6:.0f} us per scan, over solve_time_budget {budget * 1e6:.0f} us; "
                          f"lower control_horizon or constraint_points")

    Ad, Bd = discretise(A, B, Ts)
    w_x, w_theta = params.output_weights
    if w_x < 0.0 or w_theta < 0.0:
        raise ConfigError(f"mpc: output_weights must be >= 0, got {list(params.output_weights)}")
    Q = np.zeros((n, n))
    Q[0, 0], Q[1, 1] = w_x * Ts, w_theta * Ts
    R = np.array([[params.input_weight * Ts]])
    terminal = dlqr(Ad, Bd, Q, R, name="mpc terminal weight (discrete Riccati of the cost)")
    P, K, poles = terminal.P, terminal.K, terminal.poles
    sigma = R + Bd.T @ P @ Bd
    Phi = Ad - Bd @ K

    # equilibrium for a unit cart reference: A x_s + B u_s = 0, x_s[0] = 1, θ_s = 0
    lhs = np.zeros((n + 2, n + 1))
    lhs[:n, :n], lhs[:n, n] = A, B[:, 0]
    lhs[n, 0] = lhs[n + 1, 1] = 1.0
    rhs = np.zeros(n + 2)
    rhs[n] = 1.0
    sol, *_ = np.linalg.lstsq(lhs, rhs, rcond=None)
    if np.max(np.abs(lhs @ sol - rhs)) > 1e-9:
        raise ConfigError("mpc: the plant has no equilibrium at a cart reference with the pendulum upright")
    x_s, u_s = sol[:n], float(sol[n])

    # free responses Φ^k and impulse responses h[m] = Φ^m Bd, m = 0..Ph
    powers = np.empty((Ph + 1, n, n))
    powers[0] = np.eye(n)
    for k in range(Ph):
        powers[k + 1] = Phi @ powers[k]
    impulse = powers[:Ph] @ Bd[:, 0]                         # (Ph, n): Φ^m Bd
    cumulative = np.vstack([np.zeros(n), np.cumsum(impulse, axis=0)])   # S[j] = Σ_{m<j} h[m]
    ends = np.append(starts[1:], Ph)

    def forced(k: int) -> np.ndarray:
        """(n x Ch): effect of each block's move on e_k."""
        out = np.zeros((n, Ch))
        for j, (a, b) in enumerate(zip(starts, ends)):
            top = min(b, k)
            if top > a:
                out[:, j] = cumulative[k - a] - cumulative[k - top]
        return out

    block_of_step = np.searchsorted(starts, np.arange(Ph), side="right") - 1
    input_rows = np.empty((len(input_steps), Ch))
    input_free = np.empty((len(input_steps), n))
    for r, k in enumerate(input_steps):
        input_rows[r] = -(K @ forced(k))[0]
        input_rows[r, block_of_step[k]] += 1.0
        input_free[r] = -(K @ powers[k])[0]
    angle_rows = np.empty((len(angle_steps), Ch))
    angle_free = np.empty((len(angle_steps), n))
    for r, k in enumerate(angle_steps):
        angle_rows[r] = forced(k)[1]
        angle_free[r] = powers[k][1]
    lengths = (ends - starts).astype(float)
    hessian = np.append(2.0 * float(sigma[0, 0]) * lengths, 2.0 * params.slack_weight)
    return MpcDesign(gain=K, target_state=x_s, target_input=u_s, hessian_diagonal=hessian,
                     block_starts=starts, block_of_step=block_of_step, input_steps=input_steps,
                     angle_steps=angle_steps, input_rows=input_rows, input_free=input_free,
                     angle_rows=angle_rows, angle_free=angle_free, closed_loop_poles=poles,
                     estimated_solve_time=estimate)


class PredictiveController(CartReferenceProgram):
    """Condensed MPC with hard input limits and soft angle limits, solved by DAQP each scan."""

    kind = "mpc"
    summary = "MPC with hard input and soft angle limits, DAQP every scan (seed 001)"
    trace_names = ("voltage_command", "perturbation", "slack", "qp_iterations", "solver_calls", "fallbacks")

    def __init__(self, params: Params, plan: MpcDesign, limiter_config=None) -> None:
        import daqp

        from rtctl.scaling.limits import OvervoltageLimiter

        super().__init__()
        self.params = params
        self.plan = plan
        self.cart_reference = float(params.cart_reference)
        self.Ts = float(params.sampling_period)
        k = plan.gain[0]
        self.k_position, self.k_angle, self.k_velocity, self.k_rate = (float(v) for v in k)
        self.x_target = [float(v) for v in plan.target_state]
        self.u_target = float(plan.target_input)
        self.limiter = OvervoltageLimiter(limiter_config) if (limiter_config is not None and params.follow_limiter) else None
        peak = limiter_config.peak - PEAK_MARGIN if self.limiter is not None else math.inf
        self.high_bound = min(float(params.input_limit), peak)
        self.low_bound = min(float(limiter_config.continuous), self.high_bound) if self.limiter is not None else self.high_bound
        self.angle_limit = float(params.angle_limit)
        self.n_inputs = len(plan.input_steps)
        self.n_angles = len(plan.angle_steps)
        # time (s) by which each input-constraint step's value is applied, for the allowance
        self._input_step_ends = [(int(k) + 1) * self.Ts for k in plan.input_steps]
        self._block_of_step = [int(j) for j in plan.block_of_step]
        n_var = plan.hessian_diagonal.size
        # constraint matrix: [input rows | 0], [angle rows | -1] (upper), [angle rows | +1] (lower)
        A = np.zeros((plan.rows, n_var))
        A[:self.n_inputs, :-1] = plan.input_rows
        A[self.n_inputs:self.n_inputs + self.n_angles, :-1] = plan.angle_rows
        A[self.n_inputs:self.n_inputs + self.n_angles, -1] = -1.0
        A[self.n_inputs + self.n_angles:, :-1] = plan.angle_rows
        A[self.n_inputs + self.n_angles:, -1] = 1.0
        self._free = np.vstack([plan.input_free, plan.angle_free])     # (n_u + n_θ) x n
        self._error = np.zeros(plan.gain.shape[1])
        self._response = np.zeros(self._free.shape[0])
        # bounds: n_var simple bounds (moves free, slack >= 0), then the rows
        self._upper = np.full(n_var + plan.rows, _FREE)
        self._lower = np.full(n_var + plan.rows, -_FREE)
        self._lower[n_var - 1] = 0.0
        self._n_var = n_var
        self._solver = daqp.Model()
        self._H = np.diag(plan.hessian_diagonal)
        self._A = A
        self._f = np.zeros(n_var)
        self._moves = [0.0] * (n_var - 1)   # last good plan
        self._plan_age = 0                  # scans since that plan was computed
        self.solver_calls = 0
        self.fast_path = 0
        self.fallbacks = 0
        self.failures = 0
        self.timeouts = 0
        self.max_slack = 0.0
        self.last_exitflag = 1
        self._set_bounds(np.zeros(self._free.shape[0]), len(self._input_step_ends))
        flag, _ = self._solver.setup(self._H, self._f, A, self._upper, self._lower)
        if flag < 0:
            raise ConfigError(f"mpc: DAQP refused the problem at set-up (exitflag {flag})")
        self._solver.settings = {"iter_limit": int(params.max_iterations),
                                 "time_limit": float(params.solve_time_budget)}
        self.state_channels = tuple(params.states)
        self.output_channel = params.output

    # -- set-up ---------------------------------------------------------------
    def start(self, t: float) -> None:
        if self.limiter is not None:
            self.limiter.reset()
        self._moves = [0.0] * (self._n_var - 1)
        self._plan_age = 0

    # -- the scan -------------------------------------------------------------
    def _high_steps(self) -> int:
        """How many input-constraint steps may use the high bound under the saturation rule."""
        limiter = self.limiter
        if limiter is None:
            return self.n_inputs
        if limiter.tripped:
            return 0
        remaining = limiter.allowance - limiter.used + 1e-9
        return bisect.bisect_right(self._input_step_ends, remaining)

    def _set_bounds(self, response: np.ndarray, high_steps: int) -> None:
        nv, nu, na = self._n_var, self.n_inputs, self.n_angles
        upper, lower = self._upper, self._lower
        hi, lo = self.high_bound, self.low_bound
        u0 = nv
        upper[u0:u0 + high_steps] = hi
        upper[u0 + high_steps:u0 + nu] = lo
        lower[u0:u0 + nu] = -upper[u0:u0 + nu]
        upper[u0:u0 + nu] -= response[:nu]
        lower[u0:u0 + nu] -= response[:nu]
        a0 = u0 + nu
        upper[a0:a0 + na] = self.angle_limit - response[nu:]      # θ - ε <= θ_max
        lower[a0 + na:a0 + 2 * na] = -self.angle_limit - response[nu:]   # θ + ε >= -θ_max

    def scan(self, t: float, dt: float, image: ProcessImage) -> str | None:
        inputs = image.inputs
        i0, i1, i2, i3 = self._i
        r = self.cart_reference
        xt = self.x_target
        e0 = inputs[i0] - r * xt[0]
        e1 = inputs[i1] - r * xt[1]
        e2 = inputs[i2] - r * xt[2]
        e3 = inputs[i3] - r * xt[3]
        u_lqr = r * self.u_target - (self.k_position * e0 + self.k_angle * e1
                                     + self.k_velocity * e2 + self.k_rate * e3)
        error = self._error
        error[0] = e0
        error[1] = e1
        error[2] = e2
        error[3] = e3
        np.dot(self._free, error, out=self._response)
        high = self._high_steps()
        self._set_bounds(self._response, high)
        bound0 = self.high_bound if high > 0 else self.low_bound
        nv = self._n_var
        upper, lower = self._upper, self._lower
        # c = 0 (the LQR law) feasible -> it is the optimum: no solver call
        if upper[nv:].min() >= 0.0 and lower[nv:].max() <= 0.0:
            self.fast_path += 1
            move = 0.0
            slack = 0.0
            iterations = 0.0
            self._moves[:] = [0.0] * (nv - 1)
            self._plan_age = 0
        else:
            self.solver_calls += 1
            self._solver.update(bupper=upper, blower=lower)
            z, _, flag, info = self._solver.solve()
            self.last_exitflag = flag
            iterations = float(info["iterations"])
            if flag > 0:
                moves = self._moves
                for j in range(nv - 1):
                    moves[j] = float(z[j])
                self._plan_age = 0
                move = moves[0]
                slack = float(z[nv - 1])
                if slack > self.max_slack:
                    self.max_slack = slack
            else:
                # shifted previous plan: the move the last good plan had for this step
                self.fallbacks += 1
                if info["solve_time"] >= self.params.solve_time_budget:
                    self.timeouts += 1
                else:
                    self.failures += 1
                self._plan_age += 1
                age = self._plan_age
                move = self._moves[self._block_of_step[age]] if age < len(self._block_of_step) else 0.0
                slack = float("nan")
        u = limit(-bound0, u_lqr + move, bound0)
        if self.limiter is not None:
            self.limiter.apply(t, dt, u)
        image.outputs[self._out] = u
        trace = self.trace
        trace[0] = u
        trace[1] = move
        trace[2] = slack
        trace[3] = iterations
        trace[4] = float(self.solver_calls)
        trace[5] = float(self.fallbacks)
        return None

    # -- operator access ------------------------------------------------------
    def status(self) -> dict[str, float | str]:
        return {"cart_reference": self.cart_reference, "voltage_command": self.trace[0],
                "solver_calls": self.solver_calls, "fast_path": self.fast_path,
                "fallbacks": self.fallbacks, "failures": self.failures, "timeouts": self.timeouts,
                "max_slack": self.max_slack, "last_exitflag": self.last_exitflag,
                "constraint_rows": self.plan.rows}

    def run_summary(self) -> dict[str, float | str]:
        return {"QP solves": self.solver_calls, "LQR law already feasible": self.fast_path,
                "fallbacks": self.fallbacks, "solver failures": self.failures, "over budget": self.timeouts,
                "largest angle-limit slack (rad)": self.max_slack}


def _limiter_config(profile, output: str):
    for channel in profile.io.outputs:
        if channel.name == output:
            return channel.limiter
    raise ConfigError(f"mpc: output channel {output!r} not in io.outputs "
                      f"{[c.name for c in profile.io.outputs]}")


def build(params: Params, A: np.ndarray, B: np.ndarray, limiter_config=None,
          scan_period: float | None = None, initial_states=()) -> PredictiveController:
    """Design on ``(A, B)``, check that a plan within the hard input limits exists for the
    reference step from rest and from each of ``initial_states`` (plant state vectors, SI),
    and build the program."""
    plan = design(params, A, B, scan_period)
    program = PredictiveController(params, plan, limiter_config)
    n = plan.gain.shape[1]
    for state in (np.zeros(n), *initial_states):
        _check_feasible(program, np.asarray(state, dtype=float))
    return program


def _check_feasible(program: PredictiveController, state: np.ndarray) -> None:
    """ConfigError if no plan meets the hard input limits starting from ``state``."""
    error = state - program.cart_reference * np.asarray(program.x_target)
    program._set_bounds(program._free @ error, program._high_steps())
    settings = program._solver.settings
    program._solver.settings = {"iter_limit": 10000, "time_limit": 0.0}
    program._solver.update(bupper=program._upper, blower=program._lower)
    _, _, flag, _ = program._solver.solve()
    program._solver.settings = {"iter_limit": settings["iter_limit"], "time_limit": settings["time_limit"]}
    if flag <= 0:
        raise ConfigError(f"mpc: no input plan within ±{program.high_bound:g} V meets the hard input "
                          f"limits at the {program.n_inputs} constrained steps from state "
                          f"{np.round(state, 4).tolist()} towards r_x = {program.cart_reference:g} m "
                          f"(DAQP exitflag {flag}); raise input_limit or lower the initial deviation")


def make(params: Params, profile) -> PredictiveController:
    """Design on the profile's plant and scan period and build the program (before the loop).

    Feasibility is checked from rest and from the profile's ``plant.initial`` state."""
    A, B = plant_linear_model(profile)
    initial = profile.plant.initial or {}
    start = [float(initial.get(name, 0.0)) for name in STATE_CHANNELS]
    return build(params, A, B, _limiter_config(profile, params.output), profile.scan.period, (start,))
