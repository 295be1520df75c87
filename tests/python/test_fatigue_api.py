"""The fatigue part of the conformance interface (MODEL.md section 8), checked against the
closed forms of MODEL.md section 4 and shared/data/endurance.md."""

import gc
import math

import numpy as np
import pytest

import halfjoint

SECTION8_KEYS = (
    "fatigue",
    "normalized_torque",
    "strength",
    "mht",
    "fatigue_factor",
    "recovery_factor",
    "mean_normalized_torque",
    "mdr",
)


def manenica(T):
    """Eq. (1) with T in percent, minutes -> seconds."""
    return 60.0 * np.exp(2.70 - 0.0448 * 100.0 * np.asarray(T, dtype=float))


def strength_decrement(f):
    return 1.0 - 0.3 * np.clip((np.asarray(f) - 0.4) / 0.6, 0.0, 1.0)


# --- max_holding_time ------------------------------------------------------------------


def test_max_holding_time_check_values():
    T = np.array([0.0, 0.15, 0.5, 1.0])
    mht = halfjoint.max_holding_time(T)
    assert isinstance(mht, np.ndarray) and mht.dtype == np.float64 and mht.shape == (4,)
    np.testing.assert_allclose(mht, [892.8, 455.9, 95.04, 10.12], atol=0.05)
    np.testing.assert_allclose(mht, manenica(T), rtol=1e-14)


def test_max_holding_time_scalar_and_shape():
    assert isinstance(halfjoint.max_holding_time(0.5), float)
    assert halfjoint.max_holding_time(0.5) == pytest.approx(95.04, abs=0.005)
    grid = np.linspace(0.0, 1.2, 12).reshape(3, 4)
    out = halfjoint.max_holding_time(grid)
    assert out.shape == (3, 4)
    np.testing.assert_allclose(out, manenica(grid), rtol=1e-14)
    assert halfjoint.max_holding_time([0.2, 0.3]).shape == (2,)


@pytest.mark.parametrize(
    "curve, region, table",
    [
        ("manenica", "general", [364, 233, 95, 25, 10]),
        ("rohmert", "general", [390, 152, 66, 23, 6.0]),
        ("frey_law", "general", [531, 238, 87, 34, 22]),
        ("frey_law", "elbow", [630, 257, 83, 29, 18]),
        ("frey_law", "shoulder", [283, 135, 53, 22, 15]),
    ],
)
def test_endurance_table(curve, region, table):
    loads = np.array([0.2, 0.3, 0.5, 0.8, 1.0])
    mht = halfjoint.max_holding_time(loads, curve=curve, region=region)
    np.testing.assert_allclose(mht, table, rtol=0.02)


def test_alternative_curves_are_finite_at_rest():
    for curve in ("rohmert", "rohmert_ce", "frey_law"):
        value = halfjoint.max_holding_time(0.0, curve=curve)
        assert math.isfinite(value) and 800.0 < value < 1200.0


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -0.1])
def test_max_holding_time_rejects_bad_T(bad):
    with pytest.raises(ValueError, match=r"T\[1\]"):
        halfjoint.max_holding_time(np.array([0.2, bad]))


def test_max_holding_time_rejects_unknown_names():
    with pytest.raises(ValueError, match="curve"):
        halfjoint.max_holding_time(0.2, curve="weibull")
    with pytest.raises(ValueError, match="region"):
        halfjoint.max_holding_time(0.2, curve="frey_law", region="neck")


# --- simulate_half_joint: interface ---------------------------------------------------


def test_simulate_returns_section8_keys():
    n = 50
    out = halfjoint.simulate_half_joint(np.full(n, 10.0), 50.0, 0.1)
    for key in SECTION8_KEYS:
        assert key in out, key
        assert out[key].shape == (n,) and out[key].dtype == np.float64, key
    for key in ("overloaded", "exhausted"):
        assert out[key].shape == (n,) and out[key].dtype == np.bool_
    assert out["window"].shape == (n,)


def test_simulate_outputs_are_separate_arrays_that_outlive_the_result():
    # The float outputs are rows of one block (one allocation, see expose_fatigue.cpp): each
    # is still its own 1-D array, writing one leaves the others alone, and one kept alone
    # keeps its values after the dict and the other arrays are gone.
    tau = np.linspace(0.0, 70.0, 500)
    r = halfjoint.simulate_half_joint(tau, 50.0, 0.1)
    floats = [k for k, v in r.items() if v.dtype == np.float64]
    assert len(floats) == 9
    for k in floats:
        assert r[k].shape == (500,) and r[k].flags.c_contiguous and r[k].flags.writeable
    expected = {k: r[k].copy() for k in floats}
    r["fatigue"][:] = -1.0
    for k in floats:
        if k != "fatigue":
            np.testing.assert_array_equal(r[k], expected[k])
    mdr = r["mdr"]
    del r
    gc.collect()
    _ = [np.full(500 * 9, 7.0) for _ in range(20)]  # reuse any freed memory
    np.testing.assert_array_equal(mdr, expected["mdr"])


def test_simulate_positional_and_keyword_defaults_agree():
    rng = np.random.default_rng(1)
    torque = rng.uniform(0.0, 30.0, 300)
    a = halfjoint.simulate_half_joint(torque, 60.0, 0.05)
    b = halfjoint.simulate_half_joint(torque, 60.0, 0.05, "continuous", "exact", 120.0, 10.0)
    c = halfjoint.simulate_half_joint(
        torque=torque,
        strength=np.full(300, 60.0),
        dt=np.full(300, 0.05),
        factors="continuous",
        integrator="exact",
        w_rest=120.0,
        w_load=10.0,
    )
    for key in SECTION8_KEYS:
        np.testing.assert_array_equal(a[key], b[key])
        np.testing.assert_array_equal(a[key], c[key])


def test_simulate_first_step_values():
    out = halfjoint.simulate_half_joint(np.array([20.0]), 50.0, 0.1)
    T = 20.0 / 50.0
    assert out["normalized_torque"][0] == pytest.approx(T)
    assert out["strength"][0] == pytest.approx(50.0)
    assert out["mht"][0] == pytest.approx(manenica(T))
    assert out["fatigue_factor"][0] == pytest.approx(1.0)
    assert out["recovery_factor"][0] == 0.0
    assert out["mean_normalized_torque"][0] == pytest.approx(T)
    assert out["window"][0] == 10.0
    assert out["fatigue"][0] == pytest.approx(0.1 / manenica(T))


def test_factors_continuous_and_paper_literal():
    T = np.array([0.0, 0.075, 0.15, 0.2, 0.3, 0.5])
    cont = halfjoint.simulate_half_joint(T * 100.0, 100.0, 1e-3)
    lit = halfjoint.simulate_half_joint(T * 100.0, 100.0, 1e-3, factors="paper_literal")
    np.testing.assert_allclose(cont["fatigue_factor"], np.clip((T - 0.15) / 0.15, 0, 1), atol=1e-12)
    np.testing.assert_allclose(cont["recovery_factor"], np.clip(1 - T / 0.15, 0, 1), atol=1e-12)
    np.testing.assert_allclose(lit["fatigue_factor"], [0, 0, 0.99, 1.32, 1.98, 1.0], atol=1e-9)
    np.testing.assert_allclose(lit["recovery_factor"], [1, 0.505, 0.01, 0, 0, 0], atol=1e-9)


# --- simulate_half_joint: closed forms --------------------------------------------------


@pytest.mark.parametrize("T", [0.2, 0.3, 0.6, 1.0])
def test_sustained_hold_exhausts_at_mht_over_fatigue_factor(T):
    # Strength falls once f > 0.4; a hold at constant T raises the torque with it. The
    # fatigue only rises, so the strength of step k follows from the fatigue of step k-1:
    # iterate the whole series to a fixed point (exact after a few rounds).
    dt = 0.05
    Ff = min(max((T - 0.15) / 0.15, 0.0), 1.0)
    closed = manenica(T) / Ff
    n = int(closed / dt) + 40
    st0 = 80.0
    torque = np.full(n, T * st0)
    for _ in range(30):
        out = halfjoint.simulate_half_joint(torque, st0, dt)
        f_before = np.concatenate([[0.0], out["fatigue"][:-1]])
        torque = T * st0 * strength_decrement(f_before)
    np.testing.assert_allclose(out["normalized_torque"], T, rtol=1e-12)
    t_exhausted = (np.argmax(out["exhausted"]) + 1) * dt
    assert out["exhausted"].any()
    assert t_exhausted == pytest.approx(closed, abs=2 * dt)


def test_exact_recovery_takes_mdr():
    f0, dt = 0.6, 0.25
    n = int(f0 * manenica(0.0) / dt) + 20
    out = halfjoint.simulate_half_joint(np.zeros(n), 50.0, dt, initial_fatigue=f0)
    np.testing.assert_array_equal(out["mean_normalized_torque"], 0.0)
    assert out["mdr"][0] == pytest.approx(manenica(0.0) * f0)
    t_zero = (np.argmax(out["fatigue"] == 0.0) + 1) * dt
    assert t_zero == pytest.approx(f0 * manenica(0.0), abs=1.01 * dt)
    # Linear decay: f(t) = f0 - t / mht(0).
    t = dt * np.arange(1, 200)
    np.testing.assert_allclose(out["fatigue"][:199], f0 - t / manenica(0.0), atol=1e-12)


def test_paper_euler_recovery_takes_half_f_mdr():
    f0, dt = 0.8, 0.01
    closed = f0 * (manenica(0.0) * f0) / 2.0
    n = int(closed / dt) + 1000
    out = halfjoint.simulate_half_joint(
        np.zeros(n), 50.0, dt, integrator="paper_euler", initial_fatigue=f0
    )
    t_zero = (np.argmax(out["fatigue"] == 0.0) + 1) * dt
    assert t_zero == pytest.approx(closed, rel=0.005)


def test_strength_decrement_thresholds():
    for f0, factor in [(0.4, 1.0), (0.7, 0.85), (1.0, 0.7)]:
        out = halfjoint.simulate_half_joint(np.zeros(1), 90.0, 0.1, initial_fatigue=f0)
        assert out["strength"][0] == pytest.approx(90.0 * factor)


def test_floating_average_window_of_current_torque():
    # 100 s at T = 0.25 (no strength decrement yet), then one rest step of 1 s.
    torque = np.concatenate([np.full(1000, 12.5), [0.0]])
    out = halfjoint.simulate_half_joint(torque, 50.0, 0.1)
    assert out["fatigue"][999] < 0.4
    assert out["window"][-1] == 120.0
    assert out["mean_normalized_torque"][-1] == pytest.approx(0.25 * 100.0 / 100.1, rel=1e-9)
    assert out["mdr"][-1] == pytest.approx(
        manenica(out["mean_normalized_torque"][-1]) * out["fatigue"][999], rel=1e-12
    )


def test_frame_rate_independence():
    def run(fps):
        t = (np.arange(int(600 * fps)) + 0.5) / fps
        torque = np.where(t < 200, 15.0, np.where(t < 300, 0.0, 9.0 + 6.0 * np.sin(t / 7.0)))
        return halfjoint.simulate_half_joint(torque, 60.0, 1.0 / fps)["fatigue"][
            int(fps) - 1 :: int(fps)
        ]

    f24, f60, f240 = run(24), run(60), run(240)
    assert f240.max() > 0.2
    assert np.abs(f24 - f240).max() < 0.01
    assert np.abs(f60 - f240).max() < 0.01


def test_three_compartment_model_matches_its_closed_form():
    # A constant torque through a FatigueBank of one: the three-compartment model carries
    # its own capacity loss, so no strength decrement applies and T stays TL.
    TL, st0, dt = 0.5, 40.0, 0.05
    closed = halfjoint.three_compartment_endurance_time(TL, "elbow")
    bank = halfjoint.FatigueBank(1, model="three_compartment", three_compartment="elbow")
    t = 0.0
    while t < 2.0 * closed:
        out = bank.step([TL * st0], st0, dt)
        assert out["normalized_torque"][0] == pytest.approx(TL)
        assert out["strength"][0] == st0
        t += dt
        if out["exhausted"][0]:
            break
    assert t == pytest.approx(closed, rel=0.02)


def test_three_compartment_rest_recovery_is_r_times_R():
    # From MF = f0 at rest, MF decays at r R (Looft 2018): knee r R = 15 * 0.00149 / s.
    f0, dt, n = 0.6, 0.1, 1000
    out = halfjoint.simulate_half_joint(
        np.zeros(n),
        50.0,
        dt,
        initial_fatigue=f0,
        model="three_compartment",
        three_compartment="knee",
    )
    t = dt * np.arange(1, n + 1)
    np.testing.assert_allclose(out["fatigue"], f0 * np.exp(-15 * 0.00149 * t), rtol=2e-3)


# --- FatigueBank --------------------------------------------------------------------------


def test_bank_matches_simulate_and_restores_bit_for_bit():
    rng = np.random.default_rng(3)
    n, steps = 4, 2000
    torque = rng.uniform(0.0, 25.0, (steps, n))
    bank = halfjoint.FatigueBank(
        n,
        integrator=["exact", "paper_euler", "exact", "exact"],
        curve=["manenica", "manenica", "frey_law", "manenica"],
        model=["paper", "paper", "paper", "three_compartment"],
    )
    assert len(bank) == n
    history = [bank.step(torque[k], 50.0, 1 / 24)["fatigue"] for k in range(steps // 2)]
    single = halfjoint.simulate_half_joint(torque[: steps // 2, 0], 50.0, 1 / 24)
    np.testing.assert_array_equal(np.array(history)[:, 0], single["fatigue"])
    saved = bank.save()
    first = [bank.step(torque[k], 50.0, 1 / 24)["mdr"] for k in range(steps // 2, steps)]
    bank.restore(saved)
    again = [bank.step(torque[k], 50.0, 1 / 24)["mdr"] for k in range(steps // 2, steps)]
    np.testing.assert_array_equal(np.array(first), np.array(again))
    bank.set_fatigue(0.0)
    np.testing.assert_array_equal(bank.fatigue, 0.0)


def test_bank_bad_input():
    bank = halfjoint.FatigueBank(3)
    with pytest.raises(ValueError, match=r"torque\[1\]"):
        bank.step(np.array([1.0, -1.0, 2.0]), 50.0, 0.1)
    with pytest.raises(ValueError, match="torque has length 2"):
        bank.step(np.array([1.0, 2.0]), 50.0, 0.1)
    with pytest.raises(ValueError, match=r"st0\[2\]"):
        bank.step(np.ones(3), np.array([50.0, 50.0, 0.0]), 0.1)
    with pytest.raises(ValueError, match="dt"):
        bank.step(np.ones(3), 50.0, 0.0)
    with pytest.raises(ValueError, match="w_rest"):
        halfjoint.FatigueBank(2, w_rest=0.0)
    with pytest.raises(ValueError, match="region has length 1"):
        halfjoint.FatigueBank(2, region=["elbow"])


# --- simulate_half_joint: bad input -------------------------------------------------------


def good_args(n=5):
    return np.full(n, 10.0), np.full(n, 50.0), 0.1


def test_mismatched_lengths_name_both_arguments():
    torque, _, _ = good_args(5)
    with pytest.raises(ValueError, match="strength has length 3 but torque has length 5"):
        halfjoint.simulate_half_joint(torque, np.full(3, 50.0), 0.1)
    with pytest.raises(ValueError, match="dt has length 4 but torque has length 5"):
        halfjoint.simulate_half_joint(torque, 50.0, np.full(4, 0.1))


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), float("-inf")])
def test_non_finite_torque(bad):
    torque, strength, dt = good_args()
    torque[2] = bad
    with pytest.raises(ValueError, match=r"torque\[2\].*finite"):
        halfjoint.simulate_half_joint(torque, strength, dt)


def test_negative_torque():
    torque, strength, dt = good_args()
    torque[3] = -0.5
    with pytest.raises(ValueError, match=r"torque\[3\]"):
        halfjoint.simulate_half_joint(torque, strength, dt)


@pytest.mark.parametrize("bad", [0.0, -10.0, float("nan"), float("inf")])
def test_bad_strength(bad):
    torque, strength, dt = good_args()
    strength[1] = bad
    with pytest.raises(ValueError, match=r"strength\[1\]"):
        halfjoint.simulate_half_joint(torque, strength, dt)
    with pytest.raises(ValueError, match="strength"):
        halfjoint.simulate_half_joint(torque, bad, dt)


@pytest.mark.parametrize("bad", [0.0, -0.1, float("nan"), float("inf")])
def test_bad_dt(bad):
    torque, strength, _ = good_args()
    with pytest.raises(ValueError, match="dt"):
        halfjoint.simulate_half_joint(torque, strength, bad)
    dts = np.full(5, 0.1)
    dts[4] = bad
    with pytest.raises(ValueError, match=r"dt\[4\]"):
        halfjoint.simulate_half_joint(torque, strength, dts)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"factors": "linear"}, "factors"),
        ({"integrator": "rk4"}, "integrator"),
        ({"curve": "weibull"}, "curve"),
        ({"region": "neck"}, "region"),
        ({"model": "hill"}, "model"),
        ({"three_compartment": "tail"}, "three_compartment"),
        ({"w_rest": 0.0}, "w_rest"),
        ({"w_load": -1.0}, "w_load"),
        ({"initial_fatigue": 1.5}, "initial_fatigue"),
        ({"bin_width": 0.5}, "bin_width"),
    ],
)
def test_bad_options_name_the_argument(kwargs, name):
    torque, strength, dt = good_args()
    with pytest.raises(ValueError, match=name):
        halfjoint.simulate_half_joint(torque, strength, dt, **kwargs)


def test_torque_must_be_one_dimensional():
    with pytest.raises(ValueError, match="torque"):
        halfjoint.simulate_half_joint(np.ones((2, 3)), 50.0, 0.1)
    with pytest.raises(ValueError, match="torque"):
        halfjoint.simulate_half_joint("heavy", 50.0, 0.1)


def test_empty_series():
    out = halfjoint.simulate_half_joint(np.zeros(0), 50.0, 0.1)
    assert all(out[k].shape == (0,) for k in SECTION8_KEYS)
