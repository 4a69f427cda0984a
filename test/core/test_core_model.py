"""The model core without ROS: statics, kernel against reference, chunking, errors, Table 1."""

import math
import subprocess
import sys

import numpy as np
import pytest

from bolt_vib_ros.core import (
    BoltParameters, ParameterError, Simulator, detect_steady_state, simulate)
from bolt_vib_ros.core import tableau
from bolt_vib_ros.core.layouts import CYCLE, SAMPLE, STATE
from bolt_vib_ros.core.reference import bolt_rhs, rk_solve, rk_step
from bolt_vib_ros.study.cli import TABLE1_PAPER


@pytest.mark.parametrize('preload', [5.0, 20.0, 100.0])
def test_no_vibration_keeps_preload(preload):
    result = simulate(BoltParameters(preload=preload, accel_amplitude=0.0), cycles=1000)
    clamp = result.cycles[:, CYCLE.mean_clamp_force]
    assert clamp.size == 1000
    assert np.max(np.abs(result.cycles[:, CYCLE.min_clamp_force] - preload)) < 1e-6
    assert np.max(np.abs(result.cycles[:, CYCLE.max_clamp_force] - preload)) < 1e-6
    # Every contact closed and sticking all the time.
    for col in (CYCLE.contact_thread, CYCLE.contact_head, CYCLE.contact_base, CYCLE.stick_thread,
                CYCLE.stick_head):
        assert np.all(result.cycles[:, col] == 1.0)


def test_static_equilibrium_accelerations_are_zero():
    # At rest in the pre-loaded state (x = y = z = 0, no base motion) the paper's statics
    # (eqs 7-9) must balance eqs 1-3: every acceleration zero (1e-13 m/s^2 is rounding of
    # forces of ~30 N on 10 g), and the clamp force is the pre-load.
    # The tuple is read by the names of its layout (layouts.AUX), so a mislabelled column
    # fails here.
    from bolt_vib_ros.core.layouts import AUX
    from bolt_vib_ros.core.model import MODE_STICK, R_BASE, R_HEAD, R_UPPER, bolt_forces
    for preload in (5.0, 30.0, 100.0):
        params = BoltParameters(preload=preload, accel_amplitude=0.0)
        r = bolt_forces(params.to_array(), 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        assert len(r) == len(AUX)
        assert max(abs(r[AUX.xdd]), abs(r[AUX.ydd]), abs(r[AUX.zdd])) < 1e-11
        assert r[AUX.clamp_force] == pytest.approx(preload, abs=1e-12)
        # Hand statics of eqs 1-3 with F_h = 0: base N_i = P, head N_h = P - m_c g, thread
        # N_t = (N_h - m_b g) cos(beta), thread friction F_t = -(N_h - m_b g) sin(beta). (The
        # accelerations alone cannot tell: Karnopp's stick forces, eqs 12-13, zero them.)
        n_h = preload - params.m_c * params.g
        assert r[AUX.base_normal_force] == pytest.approx(preload, rel=1e-12)
        assert r[AUX.head_normal_force] == pytest.approx(n_h, rel=1e-12)
        assert r[AUX.thread_normal_force] == pytest.approx(
            (n_h - params.m_b * params.g) * math.cos(params.beta), rel=1e-12)
        assert r[AUX.thread_friction_force] == pytest.approx(
            -(n_h - params.m_b * params.g) * math.sin(params.beta), rel=1e-9)
        assert r[AUX.head_friction_force] == pytest.approx(0.0, abs=1e-9 * preload)
        # Both interfaces stick at rest, the lower flank is open, and the upper flank, head
        # and base push.
        assert r[AUX.thread_mode] == r[AUX.head_mode] == MODE_STICK
        assert r[AUX.lower_flank] == 0.0
        assert r[AUX.regime] & (R_UPPER | R_HEAD | R_BASE) == R_UPPER | R_HEAD | R_BASE
        assert abs(r[8]) < 1e-9


def test_kernel_matches_reference_integrator():
    params = BoltParameters(preload=40.0)
    dt = 1e-6
    n = 300
    sim = Simulator(params, dt, method='fixed')
    sim.advance(n)
    reference = rk_solve(bolt_rhs(params), 0.0, np.zeros(6), dt, n)
    np.testing.assert_allclose(sim.state[:6], reference, rtol=1e-9, atol=1e-15)
    assert sim.time == pytest.approx(n * dt)


def test_chunked_advance_equals_one_call():
    params = BoltParameters(preload=35.0)
    one = Simulator(params, method='fixed')
    whole = one.advance(40000, decimation=100)
    two = Simulator(params, method='fixed')
    parts = [two.advance(n, decimation=100) for n in (12345, 7655, 20000)]
    np.testing.assert_array_equal(one.state, two.state)
    np.testing.assert_array_equal(whole.samples, np.concatenate([p.samples for p in parts]))
    np.testing.assert_array_equal(whole.cycles, np.concatenate([p.cycles for p in parts]))
    np.testing.assert_array_equal(one.counters, two.counters)


def test_table_base_equals_sine_base_to_interpolation_error():
    params = BoltParameters(preload=40.0)
    dt = 1e-6
    n = 4000
    t = np.arange(n + 1) * dt
    base = (params.w0 * np.sin(params.omega * t),
            params.w0 * params.omega * np.cos(params.omega * t),
            -params.accel_amplitude * np.sin(params.omega * t))
    sine = Simulator(params, dt).advance(n, decimation=100)
    table = Simulator(params, dt).advance(n, decimation=100, base=base)
    np.testing.assert_allclose(table.samples[:, SAMPLE.clamp_force],
                               sine.samples[:, SAMPLE.clamp_force], atol=1e-3)


def test_samples_and_cycles_are_consistent():
    params = BoltParameters(preload=45.0)
    chunk = Simulator(params).advance(20000, decimation=10)
    assert chunk.samples.shape == (2000, len(SAMPLE))
    np.testing.assert_allclose(np.diff(chunk.samples[:, SAMPLE.t]), 1e-5, rtol=1e-9)
    assert chunk.cycles.shape[0] == 10
    np.testing.assert_allclose(chunk.cycles[:, CYCLE.t_end], np.arange(1, 11) * 2e-3)
    first = chunk.samples[:200, SAMPLE.clamp_force]
    assert chunk.cycles[0, CYCLE.min_clamp_force] <= first.min() + 1e-12
    assert chunk.cycles[0, CYCLE.max_clamp_force] >= first.max() - 1e-12
    theta = chunk.samples[:, SAMPLE.x]
    assert np.all(np.isfinite(theta))


# dt against dt/2 on rows with a large, fragile effect (issue 10, item 8): 17 N tightens by
# 6.6 N; 55 N loosens by 7.9 N (slow set). 0.1 N is the step study's convergence criterion.
# 17 N: up to 6000 cycles (the default settles after 4500 at dt = 1e-6 s).
@pytest.mark.parametrize('preload, cycles', [
    (17.0, 6000), pytest.param(55.0, 10000, marks=pytest.mark.slow)])
def test_step_size_convergence_on_informative_rows(preload, cycles):
    params = BoltParameters(preload=preload)
    coarse = simulate(params, cycles=cycles, dt=1e-6, stop_when_settled=True)
    fine = simulate(params, cycles=cycles, dt=5e-7, stop_when_settled=True)
    assert coarse.steady.settled and fine.steady.settled
    assert abs(coarse.steady.clamp_force - preload) > 5.0
    assert abs(coarse.steady.clamp_force - fine.steady.clamp_force) < 0.1


@pytest.mark.parametrize('preload', [20.0, 40.0, 45.0])
def test_quick_table1_rows(preload):
    paper_force, _, paper_change, _ = TABLE1_PAPER[preload]
    result = simulate(BoltParameters(preload=preload), cycles=3000)
    steady = result.steady
    assert abs(steady.clamp_force - paper_force) <= 0.2
    assert math.copysign(1.0, steady.change_pct) == math.copysign(1.0, paper_change)


_KNOWN_MISSES = {12.0, 15.0}   # settle on a lower steady state (README, "Table 1")


@pytest.mark.slow
@pytest.mark.parametrize('preload', [
    pytest.param(p, marks=pytest.mark.xfail(strict=True, reason='lower steady state, README'))
    if p in _KNOWN_MISSES else p for p in sorted(TABLE1_PAPER)])
def test_every_table1_row(preload):
    paper_force = TABLE1_PAPER[preload][0]
    result = simulate(BoltParameters(preload=preload), cycles=40000, stop_when_settled=True)
    assert abs(result.steady.clamp_force - paper_force) <= 0.2


def test_divergence_is_detected_and_state_stays_finite():
    # At 20,000 m/s^2 the impacts are too hard for a 5 us step (it survives at 1 us).
    params = BoltParameters(preload=20.0, accel_amplitude=20000.0)
    sim = Simulator(params, dt=5e-6)
    chunk = sim.advance(40000)
    assert chunk.diverged
    assert np.all(np.isfinite(sim.state))
    assert sim.advance(100).steps == 0
    sim.reset()
    assert not sim.diverged


@pytest.mark.parametrize('name, value', [
    ('m_b', 0.0), ('m_c', -1.0), ('k_t', 0.0), ('k_h', -5.0), ('c_t', -1.0),
    ('mu_t', float('nan')), ('beta', 0.0), ('preload', float('inf')), ('frequency', 0.0),
    ('v_min', 0.0), ('deflection_model', 'elastic'), ('preload', 'ten'), ('g', True),
])
def test_invalid_parameters_raise_clear_errors(name, value):
    with pytest.raises(ParameterError) as info:
        BoltParameters(**{name: value})
    assert name in str(info.value)


def test_preload_below_weight_is_rejected():
    with pytest.raises(ParameterError, match='weight'):
        BoltParameters(preload=0.2, m_c=1.0)


@pytest.mark.parametrize('dt', [0.0, -1e-6, float('nan'), 5e-5, 1e-3])
def test_unusable_dt_is_rejected(dt):
    with pytest.raises(ParameterError, match='dt'):
        Simulator(BoltParameters(), dt=dt)


def test_stability_bound_is_real():
    params = BoltParameters()
    bound = params.max_stable_dt()
    assert 5e-6 < bound < 1e-4
    # At the bound the integration survives a disturbance of the component ...
    rest = params.replace(accel_amplitude=0.0)
    stable = Simulator(rest, dt=bound, method='fixed')
    stable.state[STATE.z] += 1e-9
    assert not stable.advance(20000).diverged
    assert abs(stable.clamp_force() - params.preload) < 1e-6
    # ... and at ten times it blows up (check_dt rejects that dt, so it is set directly).
    unstable = Simulator(rest, dt=bound, method='fixed')
    unstable.dt = 10.0 * bound
    unstable.state[STATE.z] += 1e-9
    assert unstable.advance(2000).diverged


def _stability_polynomial(z):
    """R(z) = 1 + z b^T (I - z A)^-1 1 of the tableau's fifth-order method."""
    a, b = tableau.A[:6, :6], tableau.B[:6]
    return 1.0 + z * b @ np.linalg.solve(np.eye(6) - z * a, np.ones(6))


def test_stability_bound_against_the_linearised_contact_system():
    # Independent estimate: the eigenvalues of the contact system linearised at the
    # pre-loaded state (central differences of the right-hand side; friction off, so the
    # bolt's stiff mode between thread and head is not frozen by stick), and the largest
    # h with |R(h lambda)| <= 1 for all of them. The bound must lie below it, with about
    # the safety factor 1/2 that docs/model.md states.
    from bolt_vib_ros.core.model import A_XDD, A_YDD, A_ZDD, bolt_forces
    params = BoltParameters(accel_amplitude=0.0, mu_h=0.0, mu_t=0.0, mu_hs=0.0, mu_ts=0.0)
    p = params.to_array()

    def f(s):
        r = bolt_forces(p, *s, 0.0, 0.0, 0.0)
        return np.array([s[3], s[4], s[5], r[A_XDD], r[A_YDD], r[A_ZDD]])

    jac = np.empty((6, 6))
    for j in range(6):
        e = np.zeros(6)
        e[j] = 1e-10 if j < 3 else 1e-7
        jac[:, j] = (f(e) - f(-e)) / (2.0 * e[j])
    lam = [v for v in np.linalg.eigvals(jac) if abs(v) > 1.0]
    assert max(abs(v) for v in lam) > 5e4    # the bolt mode sqrt((k_t + k_h) / m_b)

    def stable(h):
        return all(abs(_stability_polynomial(h * v)) <= 1.0 + 1e-12 for v in lam)

    lo, hi = 1e-7, 1e-3
    for _ in range(50):
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    h_star = lo
    bound = params.max_stable_dt()
    assert 0.4 * h_star < bound < h_star
    # Integrating the linearised system with the tableau: bounded just below h*, growing
    # just above it.
    y0 = np.real(np.linalg.eig(jac)[1][:, np.argmax(np.abs(np.linalg.eigvals(jac)))])

    def grow(h, n=400):
        y = y0.copy()
        for _ in range(n):
            y = rk_step(lambda t, v: jac @ v, 0.0, y, h)
        return np.linalg.norm(y) / np.linalg.norm(y0)

    assert grow(0.95 * h_star) < 2.0
    assert grow(1.05 * h_star) > 10.0


def test_steady_state_detection_on_synthetic_series():
    n = 5000
    cycles = np.arange(n)
    series = 25.0 - 5.0 * np.exp(-cycles / 300.0) + 0.01 * np.sin(cycles)
    st = detect_steady_state(series, 20.0, 2e-3)
    assert st.clamp_force == pytest.approx(25.0, abs=0.02)
    assert st.plusminus == pytest.approx(0.01, abs=2e-3)
    assert st.settled
    # 5 N away, band 0.05 N + 0.01: exp(-c/300) * 5 < 0.06 -> c ~ 1330.
    assert 1200 < st.cycles_to_steady < 1450
    assert st.change_pct == pytest.approx(25.0, abs=0.1)
    drifting = 20.0 + cycles * 1e-3
    assert not detect_steady_state(drifting, 20.0, 2e-3).settled
    with pytest.raises(ValueError):
        detect_steady_state([], 20.0, 2e-3)
    with pytest.raises(ValueError):
        detect_steady_state([1.0, float('nan')], 20.0, 2e-3)


def test_core_does_not_import_rclpy():
    code = ('import sys; import bolt_vib_ros.core, bolt_vib_ros.study.cli; '
            'import bolt_vib_ros.core.reference; '
            "bad = [m for m in sys.modules if m.startswith('rclpy') or m.startswith('rcl')]; "
            'print(bad); sys.exit(1 if bad else 0)')
    proc = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr


@pytest.mark.parametrize('method', ['hybrid', 'fixed'])
def test_a_shorter_period_while_a_cycle_runs_starts_the_next_cycle_now(method):
    """A frequency raised while a statistics cycle runs (a node's live change, 1 Hz ->
    500 Hz after 0.3 s): the running cycle ends at the next step and the next ones are one
    new period (2 ms) long. Before, the cycle start lagged 0.3 s behind and one cycle closed
    per step until it caught up, writing past the chunk's cycle rows (heap corruption: the
    node aborted in the parameter fuzzing test)."""
    slow = BoltParameters(frequency=1.0, accel_amplitude=0.0)
    sim = Simulator(slow, 1.0e-6, method=method)
    first = sim.advance(300_000)
    assert first.cycles.shape[0] == 0                   # 0.3 s of a 1 s cycle
    sim.set_params(BoltParameters(frequency=500.0, accel_amplitude=0.0))
    chunk = sim.advance(5_000, decimation=1_000)        # 5 ms
    t_end = chunk.cycles[:, CYCLE.t_end]
    assert chunk.cycles.shape[0] == 3, t_end            # at 0.300001, ~0.302, ~0.304 s
    assert t_end[0] == pytest.approx(0.3, abs=2e-5)
    assert np.diff(t_end) == pytest.approx([2e-3, 2e-3], abs=2e-5)
    assert chunk.samples.shape[0] == 5
    again = sim.advance(10_000)
    assert np.diff(np.r_[t_end[-1], again.cycles[:, CYCLE.t_end]]) == pytest.approx(
        np.full(5, 2e-3), abs=2e-5)
