"""Identification on the simulated crane: the experiment, the fit, and designs from the result.

Every plant is excited by the closed-loop experiment designed from the *paper's* crane file
(the user's nominal guess), measured through 4096-count encoders with Gaussian noise of 0.3
counts; the fit starts from the nominal values. Issue 10 asks for the plant's parameters within
2 % (Coulomb friction within 10 %), and for gains designed from the identified crane that meet
the paper's acceptance numbers on the plant, including plants far from Table I on which the
paper's own gains fail.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
import pytest

from crane_servo.design.gains import design, discretize_axis
from crane_servo.experiments.acceptance import check_trips, passed
from crane_servo.experiments.paper import Scenario, run_scenario
from crane_servo.identification.estimate import (Identification, IdentificationError,
                                                 fit_axis, identify, log_data, segments)
from crane_servo.identification.excitation import ExcitationSettings, design_excitation
from crane_servo.identification.player import simulate_excitation
from crane_servo.identification.report import errors_against
from crane_servo.model.params import CraneParams, paper_crane
from crane_servo.sim.options import PlantOptions

P = paper_crane()
#: The plants of issue 10: a winch with 5x the force per volt and half the time constant, a
#: trolley with a quarter of the mass, 5x the Coulomb friction on both axes, a 2.5x load.
PLANTS: dict[str, CraneParams] = {
    "paper": P,
    "winch_5x_force_half_time_constant": dataclasses.replace(P, hoist=P.hoist.scaled(K=5, J=0.5)),
    "trolley_quarter_mass": dataclasses.replace(P, travel=P.travel.scaled(J=0.25)),
    "coulomb_5x": dataclasses.replace(P, travel=P.travel.scaled(alpha1=5, alpha2=5),
                                      hoist=P.hoist.scaled(alpha1=5, alpha2=5)),
    "load_2kg": dataclasses.replace(P, mass=2.0),
}
FAR = [name for name in PLANTS if name != "paper"]
NOISY = PlantOptions(noise_std=(0.3, 0.3, 0.3), seed=3)


def _nominal(truth: CraneParams) -> CraneParams:
    """The user's crane file: Table I, with the load they weighed."""
    return dataclasses.replace(P, mass=truth.mass)


@functools.lru_cache(maxsize=None)
def _identified(name: str) -> Identification:
    truth = PLANTS[name]
    played = simulate_excitation(design_excitation(_nominal(truth)), truth, NOISY)
    assert all(p.stopped is None for p in played)  # no safety limit tripped on any plant
    return identify([log_data(p.trace, p.session.name) for p in played], _nominal(truth))


@pytest.mark.parametrize("name", list(PLANTS))
def test_identification_recovers_the_plant(name: str) -> None:
    errors = errors_against(_identified(name), PLANTS[name])
    # Achieved: at most 0.15 % on J, B, K and 0.3 % on the friction levels (the strong
    # winch's, whose Coulomb level is 0.2 V of its drive); the bounds: 2 % and 10 %.
    for key, err in errors.items():
        limit = 0.10 if "alpha" in key else 0.02
        assert abs(err) <= limit, f"{name}: {key} off by {100 * err:+.2f} %"


@pytest.mark.parametrize("name", list(PLANTS))
def test_discrete_model_and_intervals(name: str) -> None:
    ident = _identified(name)
    truth = PLANTS[name]
    for fit in ident.axes():
        a, b, bd = discretize_axis(getattr(truth, fit.axis), 0.01)
        # a, b, bd follow from J, B, K within 2 %: the same bound.
        assert fit.a == pytest.approx(a, rel=0.02)
        assert fit.b == pytest.approx(b, rel=0.02)
        assert fit.bd == pytest.approx(bd, rel=0.02)
        # The 95 % intervals are narrow (achieved <= 0.4 % for J, B, K; <= 1 % for the
        # friction of the strong winch, whose Coulomb level is 0.2 V of its drive): the
        # experiment excites every parameter. They leave out the model's small neglected
        # terms (sin^2 theta inertia), so they are not asserted to cover the truth.
        for key in ("J", "B", "K", "alpha1", "alpha2"):
            assert 0 < fit.relative_ci(key) < (0.05 if "alpha" in key else 0.01), \
                f"{fit.axis}.{key}"
        # Residuals at the encoder quantization and noise (achieved 24 um travel, 8.5 um
        # hoist: q / sqrt(12) = 17 / 6 um, plus 0.3 counts of noise); the bound, two counts
        # (115 / 41 um), is about 5x that.
        q = truth.resolution[0 if fit.axis == "travel" else 1]
        assert fit.rms_residual < 2 * q


def test_no_rope_offset_in_the_simulated_crane() -> None:
    # The simulated pendulum has the measured rope length, so the offset is 0 within half a
    # millimetre (achieved: 0.08 mm or less on every plant, intervals 0.06-0.14 mm).
    for name in PLANTS:
        ident = _identified(name)
        assert ident.rope_offset is not None and abs(ident.rope_offset) < 5e-4, name
        assert ident.rope_offset_ci95 is not None and ident.rope_offset_ci95 < 5e-4, name


def _run_paper_trips(crane: CraneParams, truth: CraneParams) -> list:
    run = run_scenario(design(crane), Scenario("check", k_theta=0.2, plant_crane=truth),
                       backend="python")
    return check_trips(run.trips)


@pytest.mark.parametrize("name", FAR)
def test_identified_design_meets_the_paper_on_the_plant(name: str) -> None:
    truth = PLANTS[name]
    ident = _identified(name)
    results = _run_paper_trips(ident.crane, truth)
    assert passed(results), "\n".join(r.line() for r in results)
    # ...while the paper's gains (Table I, 0.8 kg) fail on the same plant: the test is not
    # one any design passes.
    assert not passed(_run_paper_trips(P, truth))


def test_paper_gains_are_unstable_on_the_strong_winch() -> None:
    truth = PLANTS["winch_5x_force_half_time_constant"].hoist
    a, b, _ = discretize_axis(truth, 0.01)
    A, B = np.array([[1.0, 0.01], [0.0, a]]), np.array([[0.0], [b]])
    paper_k = design().hoist.K
    assert np.max(np.abs(np.linalg.eigvals(A - B @ paper_k))) > 1.0  # 1.095: unstable
    ident_k = design(_identified("winch_5x_force_half_time_constant").crane).hoist.K
    poles = np.sort(np.abs(np.linalg.eigvals(A - B @ ident_k)))
    # The identified design puts the true loop's poles where the paper asks (0.73, 0.74)
    # within the identification error.
    assert poles == pytest.approx([0.73, 0.74], abs=0.01)


def test_one_load_cannot_scale_the_hoist() -> None:
    played = simulate_excitation(design_excitation(P, ExcitationSettings(added_load=0.0,
                                                                         speeds=(0.05,))))
    logs = [log_data(p.trace, p.session.name) for p in played]
    with pytest.raises(IdentificationError, match="added load"):
        fit_axis(logs, P, "hoist")


def test_segments_never_span_a_reversal() -> None:
    # The strong winch reverses under the PRBS (its loop is 5x the nominal): a segment must
    # hold one direction of motion throughout, or the friction level in it is wrong.
    truth = PLANTS["winch_5x_force_half_time_constant"]
    played = simulate_excitation(design_excitation(P), truth, NOISY)
    hoist = next(p for p in played if p.session.name == "hoist")
    log = log_data(hoist.trace, "hoist")
    found = segments(log)
    assert len(found) >= 3
    v = hoist.trace["v_l"]
    for s in found:
        assert np.all(v[s.start:s.stop] * s.direction > 0)


def test_log_without_a_column_is_refused() -> None:
    played = simulate_excitation(design_excitation(P, ExcitationSettings(speeds=(0.1,))))
    trace = played[0].trace
    cols = tuple(c for c in trace.columns if c != "u_l")
    bare = type(trace)(len(trace), cols)
    bare.data = trace.data[:, [trace.index[c] for c in cols]]
    bare.n_filled = len(trace)
    with pytest.raises(IdentificationError, match="u_l"):
        log_data(bare, "bare.csv")


def test_rope_offset_of_a_load_hanging_below_the_rope_end() -> None:
    # A pendulum 30 mm longer than the measured rope (the load's centre of mass below the
    # hook), sampled by the 4096-count swing encoder with the trolley and hoist still: the
    # fit finds the offset (achieved: 0.02 mm off, interval 0.035 mm).
    from crane_servo.identification.estimate import LogData
    from crane_servo.identification.swing import _pendulum, rope_offset

    q = 2 * np.pi / 4096
    theta = np.round(_pendulum(0.28, 9.81, 0.08, 0.0, 0.01, 600) / q) * q
    y = np.column_stack([np.full(600, 0.05), np.full(600, 0.25), theta])
    log = LogData("swing", "travel", 0.01, y, np.zeros((600, 2)), 0.8)
    found = rope_offset([log], 9.81)
    assert found is not None
    offset, ci = found
    assert offset == pytest.approx(0.03, abs=1e-4)
    assert 0 < ci < 1e-4


def test_a_safety_limit_ends_the_session_and_keeps_its_log() -> None:
    from crane_servo.identification.player import play_session
    from crane_servo.sim.plant import CranePlant

    ex = design_excitation(P, ExcitationSettings(speeds=(0.1,)))
    travel = dataclasses.replace(next(s for s in ex.sessions if s.axis == "travel"),
                                 window=(0.0, 0.2))
    plant = CranePlant(P, initial_state=np.array([0.05, 0.0, 0.25, 0.0, 0.0, 0.0]))
    played = play_session(travel, plant, 0.01, P.u_max)
    assert played.stopped is not None and "left its window [0, 0.2]" in played.stopped
    # The log ends at the sample before the limit, about (0.2 - 0.05) / 0.1 m/s = 1.5 s into
    # the run after the 1.5 s dwell.
    assert 250 < len(played.trace) < 350
    assert played.trace["y_x"].max() <= 0.2
