"""Gain design against the paper, checked by computations that do not use the design's code.

Table I, the poles and Table III are typed here from docs/paper_readings.md, the ZOH model is the
closed form ``a = exp(-B Ts / J)``, ``b = K (1 - a) / B``, ``bd = (1 - a) / B`` (eqs 9-12),
and every gain the controller is configured with is checked against that model: poles by
numpy's eigenvalues, K by the closed-form 2x2 pole placement, L by the error covariance it
achieves. The stability rules are those of the production code (the design, the twin's
``validate_config`` and the C++ ``validate`` behind ``cs_init``), fed with gains that must
pass and gains that must fail.
"""

from __future__ import annotations

import cmath
import dataclasses
import json
import math

import numpy as np
import pytest
import scipy.linalg

from crane_servo.controller.binding import LibraryController
from crane_servo.types.config import ControllerConfig
from crane_servo.types.config_rules import validate_config
from crane_servo.design.gains import DesignSettings, design, discretize_axis, predictor_kalman_gain
from crane_servo.errors import ConfigError, DesignError, LibraryError
from crane_servo.model.params import paper_crane

TS = 0.01
COUNTS = 4096
#: Table I as docs/paper_readings.md reads it.
TABLE_I = {
    "travel": dict(J=75e-4, B=96.3e-3, r_g=13e-3, R_p=37.5e-3, K=14e-4, alpha1=23e-4,
                   alpha2=21e-4),
    "hoist": dict(J=66e-4, B=24.55e-2, r_g=13e-3, R_p=13.5e-3, K=14e-4, alpha1=13e-4,
                  alpha2=14e-4),
}
#: Section V: closed-loop poles per axis; Table III: acceleration and speed limits.
POLES = {"travel": (0.62, 0.88), "hoist": (0.73, 0.74)}
TABLE_III = {"travel": (0.0225, 0.09), "hoist": (0.05, 0.10)}
AXES = ("travel", "hoist")

#: Machine epsilon of a double (2.2e-16); the rounding-level bounds below are small multiples.
EPS = np.finfo(float).eps


def zoh(axis: str) -> tuple[float, float, float]:
    """The closed form of the ZOH velocity loop (docs/paper_readings.md)."""
    p = TABLE_I[axis]
    a = math.exp(-p["B"] * TS / p["J"])
    return a, p["K"] * (1 - a) / p["B"], (1 - a) / p["B"]


def model(axis: str) -> dict[str, np.ndarray]:
    """Eq (12) from the closed form: A, B, Wd, C."""
    a, b, bd = zoh(axis)
    return {"A": np.array([[1.0, TS], [0.0, a]]), "B": np.array([[0.0], [b]]),
            "Wd": np.array([[0.0], [-bd]]), "C": np.array([[1.0, 0.0]])}


def gains_of(config: ControllerConfig, axis: str) -> tuple[np.ndarray, np.ndarray]:
    """K (1x2) and L (2x1) as the controller is configured with them."""
    c = getattr(config, axis)
    return np.array([[c.k_pos, c.k_vel]]), np.array([[c.l_pos], [c.l_vel]])


def place_2x2(axis: str, total: float, product: float, which: str) -> tuple[float, float]:
    """Gains putting the characteristic polynomial z^2 - total z + product on A - B K
    (``which="K"``) or A - L C (``"L"``), by matching trace and determinant by hand."""
    a, b, _ = zoh(axis)
    if which == "K":        # A - B K = [[1, Ts], [-b kp, a - b kv]]
        k_vel = (1 + a - total) / b
        return (product - a + b * k_vel) / (TS * b), k_vel
    l_pos = 1 + a - total   # A - L C = [[1 - lp, Ts], [-lv, a]]
    return l_pos, (product - (1 - l_pos) * a) / TS


@pytest.fixture(scope="module")
def gains():
    return design()


# ------------------------------------------------------------------------------------------
# Discretization and the gains the controller runs with
# ------------------------------------------------------------------------------------------

@pytest.mark.parametrize("axis", AXES)
def test_zoh_model_is_the_closed_form(gains, axis):
    """scipy's cont2discrete (the design) against exp(): equal to a few roundings (measured
    <= 2.5e-16 relative)."""
    expected = zoh(axis)
    for got in (discretize_axis(getattr(paper_crane(), axis), TS),
                (getattr(gains.config, axis).a, getattr(gains.config, axis).b,
                 getattr(gains.config, axis).bd)):
        np.testing.assert_allclose(got, expected, rtol=4 * EPS, atol=0)


@pytest.mark.parametrize("axis", AXES)
def test_configured_k_places_the_papers_poles(gains, axis):
    """eig(A - B K) with A, B from the closed form: the paper's poles. The error is rounding of
    b k_pos ~ 7 and b k_vel ~ 0.4 (measured 4e-15, hoist)."""
    m = model(axis)
    k, _ = gains_of(gains.config, axis)
    eig = np.sort(np.linalg.eigvals(m["A"] - m["B"] @ k))
    np.testing.assert_allclose(eig.imag, 0.0, atol=0)
    np.testing.assert_allclose(eig.real, POLES[axis], rtol=0, atol=2e-14)


@pytest.mark.parametrize("axis", AXES)
def test_configured_k_is_the_closed_form_pole_placement(gains, axis):
    """scipy's place_poles against trace/determinant matching; the closed form cancels
    1 + a - (p1 + p2) ~ 0.2 out of ~1.7 (measured 9e-15 relative)."""
    k, _ = gains_of(gains.config, axis)
    np.testing.assert_allclose(k[0], place_2x2(axis, sum(POLES[axis]),
                                               math.prod(POLES[axis]), "K"), rtol=3e-14)


def test_block_diagonal_loop_has_the_four_poles_in_the_papers_order(gains):
    """The paper lists [0.62 0.88 0.73 0.74] for the state (x, v_x, l, v_l)."""
    A = scipy.linalg.block_diag(model("travel")["A"], model("hoist")["A"])
    B = scipy.linalg.block_diag(model("travel")["B"], model("hoist")["B"])
    K = scipy.linalg.block_diag(gains_of(gains.config, "travel")[0],
                                gains_of(gains.config, "hoist")[0])
    eig = np.sort(np.linalg.eigvals(A - B @ K).real)
    np.testing.assert_allclose(eig, [0.62, 0.73, 0.74, 0.88], rtol=0, atol=2e-14)


@pytest.mark.parametrize("axis, modulus", [("travel", 0.36), ("hoist", 0.23)])
def test_observer_is_faster_than_the_loop_as_the_readme_says(gains, axis, modulus):
    """|eig(A - L C)| is 0.361 / 0.235 (README "Readings of the paper": |0.36|, |0.23|, i.e.
    to +-0.005), below the loop's smallest pole 0.62 / 0.73 (docs/paper_readings.md: faster)."""
    m = model(axis)
    _, l_gain = gains_of(gains.config, axis)
    radius = np.abs(np.linalg.eigvals(m["A"] - l_gain @ m["C"]))
    assert radius.max() == pytest.approx(modulus, abs=0.005)
    assert radius.max() < min(POLES[axis])


def noise(axis: str) -> tuple[np.ndarray, np.ndarray]:
    """The Kalman design's Q and R per gains.py's docstring, from Table I."""
    p = TABLE_I[axis]
    q = 2 * math.pi * p["R_p"] / COUNTS                  # encoder resolution [m]
    bd = zoh(axis)[2]
    return np.diag([0.0, (bd * max(p["alpha1"], p["alpha2"])) ** 2]), np.array([[q * q / 12]])


@pytest.mark.parametrize("axis", AXES)
def test_noise_covariances_are_encoder_quantization_and_one_friction_level(gains, axis):
    q_exp, r_exp = noise(axis)
    g = getattr(gains, axis)
    np.testing.assert_allclose(g.R, r_exp, rtol=2 * EPS)
    np.testing.assert_allclose(g.Q, q_exp, rtol=4 * EPS, atol=0)


@pytest.mark.parametrize("axis", AXES)
def test_observer_gain_minimizes_the_prediction_error_covariance(gains, axis):
    """The steady-state predictor Kalman gain is the L whose error covariance
    P_L = (A - L C) P_L (A - L C)' + Q + L R L' (a Lyapunov equation, no Riccati solver) is the
    DARE's P, and any other L gives a larger trace(P_L).

    P_L vs P: measured 2.5e-11 relative (hoist; P's entries span 8 decades). A 1 % change of
    either entry of L raises trace(P_L) by 2e-5 to 7e-5 relative (second order: L is the
    stationary point).
    """
    m = model(axis)
    q_mat, r_mat = noise(axis)
    _, l_gain = gains_of(gains.config, axis)

    def covariance(l_mat: np.ndarray) -> np.ndarray:
        f = m["A"] - l_mat @ m["C"]
        return scipy.linalg.solve_discrete_lyapunov(f, q_mat + l_mat @ r_mat @ l_mat.T)

    p_l = covariance(l_gain)
    p_dare = scipy.linalg.solve_discrete_are(m["A"].T, m["C"].T, q_mat, r_mat)
    np.testing.assert_allclose(p_l, p_dare, rtol=1e-10, atol=0)
    # the innovation form of the same gain, L = A P C' (C P C' + R)^-1, with that P_L
    # (measured 1.5e-11 relative: P_L's own error)
    innovation = m["C"] @ p_l @ m["C"].T + r_mat
    np.testing.assert_allclose(l_gain, m["A"] @ p_l @ m["C"].T / innovation, rtol=5e-11)
    for i in range(2):
        for factor in (0.99, 1.01):
            other = l_gain.copy()
            other[i, 0] *= factor
            assert np.trace(covariance(other)) > np.trace(p_l) * (1 + 5e-6), (i, factor)


@pytest.mark.parametrize("a, q, r", [(1.0, 0.3, 0.7), (0.8, 0.3, 0.7), (0.5, 1e-4, 2.0)])
def test_predictor_kalman_gain_of_a_scalar_system_is_the_quadratic_root(a, q, r):
    """x+ = a x + w, y = x + v: p = a^2 p r / (p + r) + q, so
    p^2 + (r - a^2 r - q) p - q r = 0 and L = a p / (p + r) (measured to 2e-16)."""
    c1 = r - a * a * r - q
    p = (-c1 + math.sqrt(c1 * c1 + 4 * q * r)) / 2
    got = predictor_kalman_gain(np.array([[a]]), np.array([[1.0]]), np.array([[q]]),
                                np.array([[r]]))
    assert float(got[0, 0]) == pytest.approx(a * p / (p + r), rel=1e-13)


#: The paper's observer gains (l_pos, l_vel) from the DARE solved to 50 digits (mpmath: the
#: Riccati recursion from scipy's solution, 300 steps at mp.dps = 50, same double inputs).
EXACT_L = {"travel": ("1.4163464810452417206", "49.652040898783706901"),
           "hoist": ("1.4727493364152770623", "38.111629696404692548")}


@pytest.mark.parametrize("axis", ["travel", "hoist"])
def test_observer_gain_is_the_dares_correctly_rounded(gains, axis):
    """scipy's DARE alone is 4e-12 off on the hoist (its pencil is badly scaled: R = q^2/12);
    the long double refinement gives the exact gain to within one ulp."""
    L = getattr(gains, axis).L.ravel()
    for got, exact in zip(L, EXACT_L[axis]):
        assert abs(got - float(exact)) <= math.ulp(got), (got, exact)


def test_the_design_does_not_depend_on_the_blas_kernel():
    """The same gains, bit for bit, whichever kernel OpenBLAS picks (each kernel here is one a
    CPU of this kind may get: generic SSE3, AVX2) and with one thread."""
    import os
    import platform
    import subprocess
    import sys

    script = ("from crane_servo.design.gains import design\n"
              "print(design().config.to_json())")
    kernels = ["Prescott", "Haswell"] if platform.machine() in ("x86_64", "AMD64") else \
        ["ARMV8"]
    settings = [{"OPENBLAS_CORETYPE": k} for k in kernels] + [{"OPENBLAS_NUM_THREADS": "1"}]
    outputs = set()
    for extra in settings:
        env = {k: v for k, v in os.environ.items()
               if k not in ("OPENBLAS_CORETYPE", "OPENBLAS_NUM_THREADS")}
        env.update(extra)
        run = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True,
                             text=True, timeout=120, check=False)
        assert run.returncode == 0, (extra, run.stderr[-500:])
        outputs.add(run.stdout)
    assert len(outputs) == 1


@pytest.mark.parametrize("axis", AXES)
def test_feedforward_matrices_satisfy_the_proofs_identities(gains, axis):
    """Section IV with A, B, Wd from the closed form: A_m - B Phi = A, B_m = B Gamma,
    B Lambda = -W_d (entries of size Ts = 0.01 and 1: exact to rounding, measured 2e-18)."""
    m = model(axis)
    g = getattr(gains, axis)
    Am = np.array([[1.0, TS], [0.0, 1.0]])
    Bm = np.array([[0.0], [TS]])
    np.testing.assert_allclose(Am - m["B"] @ g.Phi, m["A"], rtol=0, atol=4 * EPS)
    np.testing.assert_allclose(m["B"] * g.gamma, Bm, rtol=0, atol=4 * EPS * TS)
    np.testing.assert_allclose(m["B"] * g.lam, -m["Wd"], rtol=0, atol=4 * EPS)


def test_config_holds_table_i_and_table_iii(gains):
    c = gains.config
    assert (c.ts, c.mass, c.gravity, c.k_theta) == (TS, 0.8, 9.81, 0.2)
    assert (c.n_final, c.n_correction) == (900, 500)              # t_f = 9 s, t_p = 5 s
    for axis in AXES:
        ax, p = getattr(c, axis), TABLE_I[axis]
        assert ax.c == pytest.approx(p["r_g"] * p["R_p"], rel=EPS)
        assert (ax.alpha1, ax.alpha2, ax.u_max) == (p["alpha1"], p["alpha2"], 24.0)
        assert (ax.accel_max, ax.speed_max) == TABLE_III[axis]


def test_json_gains_reproduce_the_poles(gains, tmp_path):
    """gains.json, read back, holds gains that place the paper's poles on the closed-form
    model and the crane of Table I."""
    path = tmp_path / "gains.json"
    gains.to_json(path)
    data = json.loads(path.read_text())
    assert data["ts"] == TS and data["crane"]["mass"] == 0.8
    for axis in AXES:
        m = model(axis)
        k = np.array(data[axis]["K"])
        l_gain = np.array(data[axis]["L"])
        eig = np.sort(np.linalg.eigvals(m["A"] - m["B"] @ k).real)
        np.testing.assert_allclose(eig, POLES[axis], rtol=0, atol=2e-14)
        observer = np.sort_complex([complex(re, im) for re, im in data[axis]["observer_poles"]])
        expected = np.sort_complex(np.linalg.eigvals(m["A"] - l_gain @ m["C"]))
        # written with repr(): the same doubles (measured difference 0)
        np.testing.assert_allclose(observer, expected, rtol=0, atol=4 * EPS)
        assert {k: v for k, v in data["crane"][axis].items()} == TABLE_I[axis]


# ------------------------------------------------------------------------------------------
# The design's own refusals (gains.py)
# ------------------------------------------------------------------------------------------

def test_k_theta_at_the_passivity_bound_is_accepted_below_it_refused():
    """Theorem condition iv: k_theta >= 1.5 |v_l|max (= 0.15000000000000002 in double, which
    is what every check compares with: 0.15 typed is just below it)."""
    bound = 1.5 * TABLE_III["hoist"][1]
    assert design(settings=DesignSettings(k_theta=bound)).k_theta == bound
    with pytest.raises(DesignError, match=r"k_theta = 0.1499 .*1.5 \|v_l\|max = 0.15"):
        design(settings=DesignSettings(k_theta=0.1499))
    assert design(settings=DesignSettings(k_theta=0.1, enforce_passivity=False)).k_theta == 0.1


@pytest.mark.parametrize("axis", AXES)
@pytest.mark.parametrize("poles, ok", [((0.5, 0.999), True), ((-0.999, 0.5), True),
                                       ((0.5, 1.0), False), ((-1.0, 0.5), False),
                                       ((0.5, 1.001), False)])
def test_design_refuses_requested_poles_on_or_outside_the_unit_circle(axis, poles, ok):
    settings = DesignSettings(**{f"{axis}_poles": poles})
    if ok:
        g = getattr(design(settings=settings), axis)
        k = np.array([[g.K[0, 0], g.K[0, 1]]])
        m = model(axis)
        np.testing.assert_allclose(np.sort(np.linalg.eigvals(m["A"] - m["B"] @ k).real),
                                   sorted(poles), rtol=0, atol=2e-15)  # measured 4.4e-16
    else:
        with pytest.raises(DesignError, match=f"^{axis}: requested poles .* unit circle"):
            design(settings=settings)


@pytest.mark.parametrize("axis", AXES)
def test_design_refuses_an_observer_slower_than_the_loop(axis):
    """A tiny process noise makes the Kalman observer slow (|eig| -> 1)."""
    sigma = [None, None]
    sigma[AXES.index(axis)] = 1e-9
    base = tuple(max(TABLE_I[a]["alpha1"], TABLE_I[a]["alpha2"]) for a in AXES)
    sigma_fd = tuple(s if s is not None else base[i] for i, s in enumerate(sigma))
    with pytest.raises(DesignError, match=f"^{axis}: observer poles .* not faster"):
        design(settings=DesignSettings(sigma_fd=sigma_fd))


# ------------------------------------------------------------------------------------------
# The run-time configuration rules: twin (validate_config) and library (C++ validate)
# ------------------------------------------------------------------------------------------

def _real(p1: float, p2: float) -> tuple[float, float]:
    return p1 + p2, p1 * p2


def _complex(radius: float, angle: float = 0.7) -> tuple[float, float]:
    z = cmath.rect(radius, angle)
    return 2 * z.real, radius * radius


#: (total, product) of the characteristic polynomial, and whether it is stable. The margins
#: (1e-3) are far above the rounding of the gains in float (1e-7 relative) and in the fixed
#: formats, so every scalar must agree.
SCALARS = ("double", "float", "fixed")
POLYNOMIALS = [
    ("real_0.999", _real(0.5, 0.999), True),
    ("real_-0.999", _real(-0.999, 0.5), True),
    ("complex_0.999", _complex(0.999), True),
    ("real_1.001", _real(0.5, 1.001), False),
    ("real_-1.001", _real(-1.001, 0.5), False),
    ("complex_1.001", _complex(1.001), False),
    ("integrator", _real(1.0, 0.5), False),
]


@pytest.mark.parametrize("which, matrix", [("K", "A - B K"), ("L", "A - L C")])
@pytest.mark.parametrize("axis", AXES)
@pytest.mark.parametrize("name, poly, stable", POLYNOMIALS, ids=[p[0] for p in POLYNOMIALS])
def test_stability_rule_of_twin_and_library(gains, which, matrix, axis, name, poly, stable):
    """Both production checks accept gains just inside the unit circle and refuse gains on or
    just outside it, naming the axis and the matrix."""
    first, second = place_2x2(axis, *poly, which)
    fields = ("k_pos", "k_vel") if which == "K" else ("l_pos", "l_vel")
    axis_config = dataclasses.replace(getattr(gains.config, axis),
                                      **dict(zip(fields, (first, second))))
    config = gains.config.replace(**{axis: axis_config})
    message = f"{axis}: eigenvalues of {matrix}"
    # The fixed formats hold gains of the size of the paper's (k_pos 2603 / 3963 V/m); the
    # -0.999 and complex cases need k_pos ~ 57000 / 27000 V/m, which fixed point refuses
    # under its own rule ("does not fit its fixed-point format", test_fixed.py).
    scalars = SCALARS if abs(first) < 1e4 else ("double", "float")
    if stable:
        validate_config(config)
        for scalar in scalars:
            LibraryController(config, scalar)
        return
    with pytest.raises(ConfigError, match=message):
        validate_config(config)
    for scalar in scalars:
        with pytest.raises(LibraryError, match=message) as info:
            LibraryController(config, scalar)
        assert info.value.name == "CS_ERR_CONFIG", scalar


def test_passivity_rule_of_twin_and_library(gains):
    """k_theta = 1.5 hoist.speed_max passes, just below is refused naming k_theta."""
    at = gains.config.replace(k_theta=1.5 * gains.config.hoist.speed_max)
    below = gains.config.replace(k_theta=0.1499)
    validate_config(at)
    LibraryController(at, "double")
    with pytest.raises(ConfigError, match="k_theta must be >= 1.5 \\* hoist.speed_max"):
        validate_config(below)
    with pytest.raises(LibraryError, match="k_theta must be >= 1.5 \\* hoist.speed_max"):
        LibraryController(below, "double")
    validate_config(below.replace(enforce_passivity=False))
    LibraryController(below.replace(enforce_passivity=False), "double")
