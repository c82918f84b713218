"""The seed 000 design report: model, Riccati, algebraic method, the seed's numbers."""

import json

import numpy as np
import pytest

from rtctl.blocks.pid190_words import words_from_gains
from rtctl.machines.cp1h_cart import design, design_model as seed000
from rtctl.profile.loader import load_profile
from rtctl.synthesis.lqr import lqr


@pytest.fixture(scope="module")
def profile():
    return load_profile("cp1h-cart")


@pytest.fixture(scope="module")
def report(profile):
    return design.report(profile)


def test_error_model_matches_the_plant_linearisation_substituted(profile):
    a = seed000.coefficients(profile)
    assert a["a1"] == pytest.approx(0.156 * 9.81 / 0.45)
    assert a["a4"] == pytest.approx((0.45 + 0.156) * 9.81 / (0.45 * 0.25))
    A, B = seed000.error_model(a)
    # eq. (19) with e_theta = -theta, e_x = -x: ddot e_theta = a4 e_theta + a5 de_x + a6 V
    assert A[4, 3] == a["a4"] and A[4, 1] == a["a5"] and B[4, 0] == a["a6"]
    assert A[1, 3] == -a["a1"] and A[1, 1] == -a["a2"] and B[1, 0] == -a["a3"]


def test_uncontrollable_mode_at_zero_and_subspace_riccati(report, profile):
    assert report["controllability_rank"] == 4
    # rtctl's own check, not scipy's failure mode (which differs by BLAS kernel): tests/design/test_checks.py
    assert report["riccati_full"]["K"] is None
    assert report["riccati_full"]["error"] == (
        "full 5-state LQR, Q = diag[1, 1, 100, 100, 1], R = 1: (A, B) is not stabilisable: the mode at s = 0 "
        "is uncontrollable (PBH test), so no stabilising Riccati solution exists")
    poles = np.array([complex(*p) for p in report["riccati_controllable"]["poles"]])
    assert np.sum(np.abs(poles) < 1e-6) == 1 and np.all(poles.real < 1e-6)
    assert report["riccati_controllable"]["residual"] < 1e-9


def test_zeta_wn_from_the_formulas_and_the_seed_disagreement(report):
    zeta, wn = seed000.zeta_wn(90.0, 3.0)
    assert zeta == pytest.approx(0.03352, abs=1e-5) and wn == pytest.approx(38.91, abs=0.01)
    assert seed000.overshoot_for(0.5) == pytest.approx(16.3, abs=0.05)
    assert seed000.settling_for(0.5, 4.0) == pytest.approx(2.03, abs=0.01)
    assert report["seed"]["zeta_wn_by_formula"] == pytest.approx([zeta, wn])


def test_algebraic_k_places_the_poles_of_eq_12(report, profile):
    A, B = seed000.error_model(seed000.coefficients(profile))
    for key, (zeta, wn) in (("formula", seed000.zeta_wn(90, 3)), ("seed_zeta_wn", (0.5, 4.0))):
        K = np.array(report["algebraic"][key]["K"])
        achieved = np.poly(A - B @ K[None, :])
        assert achieved == pytest.approx(seed000.desired_polynomial(zeta, wn), rel=1e-6, abs=1e-6)
        # the seed's fixed p-elements over-determine it: the best fit misses by orders of magnitude
        assert report["algebraic"][key]["as_printed_mismatch"] > 1.0


def test_diagonal_are_equations_recover_q_from_a_true_riccati_solution():
    # a controllable system of the structure (5a): eqs. (15a-e) must give back the diagonal Q
    A = np.array([[0, 1, 0, 0, 0], [0, -2.0, 0, -1.5, 0], [0, 0, 0, 1, 0], [0, 0, 0, 0, 1],
                  [-0.3, 4.0, 0, 30.0, 0]])
    B = np.array([[0.0], [-2.0], [0.0], [0.0], [8.0]])
    q = np.array([2.0, 1.0, 5.0, 3.0, 0.5])
    design = lqr(A, B, np.diag(q), [[0.1]])
    assert seed000.diagonal_are_q(A, B, 0.1, design.P) == pytest.approx(q, rel=1e-8)


def test_algebraic_q_is_indefinite_so_the_riccati_check_fails_and_says_so(report):
    for key in ("formula", "seed_zeta_wn"):
        check = report["riccati_check"][key]
        assert check["q_nonnegative"] is False
        assert check["same_K"] is False


def test_seed_numbers_checks(report):
    s = report["seed"]
    assert s["pid_from_K_by_eq35"] == {"Kp": 3.0, "Ti": 3.0, "Td": 2.0}
    assert s["pid_printed_as_K"] == {"Ki": 3.0, "Kd": 6.0}
    assert s["K_printed_stable_except_zero"] is False
    assert s["profile_inverted_words"] == {"proportional_band": 333, "integral_constant": 100,
                                           "derivative_constant": 200}


def test_pid_only_loops_and_the_two_loop_words_in_the_profile(report, profile):
    d = report["designs"]
    assert not d["riccati"]["pid_only_stable_except_zero"]
    assert not d["seed_K"]["pid_only_stable_except_zero"]
    assert d["angle_loop"]["pid_only_stable_except_zero"]
    two = report["two_loop"]
    assert two["discrete"]["stable"]
    params = profile.controller_config("plc-flow").params
    for loop in ("angle", "cart"):
        mine = getattr(params, loop)
        words = words_from_gains(mine.proportional_gain, mine.integral_time, mine.derivative_time, bits=16)
        assert (words.proportional_band, words.integral_constant, words.derivative_constant) == (
            two[loop]["words"]["proportional_band"], two[loop]["words"]["integral_constant"], 0)


def test_seed_k_is_unstable_on_the_derived_model_and_stable_on_the_printed_one(report):
    assert report["seed"]["K_printed_stable_except_zero"] is False
    assert report["seed"]["K_printed_stable_on_printed_model"] is True


def test_no_gear_lets_a_table_ii_set_stand(report):
    sets = report["gear"]["sets"]
    assert sets["{3,1,2}"]["G_min"] == pytest.approx(9.81 / 3, rel=1e-3)
    assert not any(e["possible"] for e in sets.values())


def test_report_is_json_and_formats(report):
    json.dumps(report, default=float)
    text = design.format_report(report)
    assert "DISAGREE" in text and "rank 4 of 5" in text and "angle loop" in text and "Two-loop design" in text
