"""The hybrid step (coarse steps where the model is smooth) against the fixed reference."""

import numpy as np
import pytest

from bolt_vib_ros.core import BoltParameters, Simulator, simulate
from bolt_vib_ros.core.layouts import COUNTER, CYCLE, SAMPLE


def test_hybrid_matches_fixed_reference_on_a_table1_row():
    params = BoltParameters(preload=40.0)
    fixed = simulate(params, cycles=2000, method='fixed')
    hybrid = simulate(params, cycles=2000, method='hybrid')
    assert hybrid.steady.settled
    assert abs(hybrid.steady.clamp_force - fixed.steady.clamp_force) < 0.1


def test_hybrid_takes_coarse_steps_where_smooth_and_keeps_statics():
    params = BoltParameters(preload=30.0, accel_amplitude=0.0)
    sim = Simulator(params, method='hybrid', coarse=8)
    chunk = sim.advance(400000, decimation=1000)
    np.testing.assert_allclose(chunk.samples[:, SAMPLE.clamp_force], 30.0, atol=1e-6)
    assert sim.counters[COUNTER.steps] == 400000
    assert np.all(chunk.cycles[:, CYCLE.stick_thread] == 1.0)


def test_hybrid_grid_samples_cycles_and_chunks():
    params = BoltParameters(preload=20.0)
    one = Simulator(params, method='hybrid')
    whole = one.advance(80000, decimation=100)
    two = Simulator(params, method='hybrid')
    parts = [two.advance(n, decimation=100) for n in (16000, 24000, 40000)]
    np.testing.assert_array_equal(whole.samples, np.concatenate([p.samples for p in parts]))
    np.testing.assert_array_equal(one.state, two.state)
    np.testing.assert_allclose(np.diff(whole.samples[:, SAMPLE.t]), 1e-4, rtol=1e-9)
    assert whole.cycles.shape[0] == 40
    np.testing.assert_allclose(whole.cycles[:, CYCLE.t_end], np.arange(1, 41) * 2e-3)
    assert one.counters[COUNTER.steps] == 80000


def test_hybrid_with_unit_coarse_is_the_fixed_step():
    params = BoltParameters(preload=45.0)
    a = Simulator(params, method='fixed')
    b = Simulator(params, method='hybrid', coarse=1)
    a.advance(30000)
    b.advance(30000)
    np.testing.assert_array_equal(a.state, b.state)


def test_hybrid_with_a_table_base_follows_the_fixed_step():
    params = BoltParameters(preload=40.0)
    n = 200000
    t = np.arange(n + 1) * 1e-6
    base = (params.w0 * np.sin(params.omega * t),
            params.w0 * params.omega * np.cos(params.omega * t),
            -params.accel_amplitude * np.sin(params.omega * t))
    a = Simulator(params, method='fixed')
    b = Simulator(params, method='hybrid')
    ca = a.advance(n, decimation=1000, base=base)
    cb = b.advance(n, decimation=1000, base=base)
    assert b.step_quantum == 8 and a.step_quantum == 1
    fa = ca.cycles[:, CYCLE.mean_clamp_force]
    fb = cb.cycles[:, CYCLE.mean_clamp_force]
    assert fa.size == fb.size == 100
    # 0.2 s of the 40 N row: both loosen by about 0.17 N along the same path.
    assert fa[-1] < 39.9 and abs(fa[-1] - fb[-1]) < 0.02


def test_bad_coarse_is_rejected():
    from bolt_vib_ros.core import ParameterError
    with pytest.raises(ParameterError, match='coarse'):
        Simulator(BoltParameters(), method='hybrid', coarse=0)


def test_coarse_step_stays_within_the_stability_bound():
    params = BoltParameters()
    assert Simulator(params, dt=1e-6, method='hybrid').step_quantum == 8
    assert Simulator(params, dt=4e-6, method='hybrid').step_quantum == 4
    assert Simulator(params, dt=1e-5, method='hybrid').step_quantum == 1
    assert Simulator(params, dt=1e-6, method='hybrid', coarse=12).step_quantum == 8
    sim = Simulator(params.replace(accel_amplitude=0.0), dt=4e-6, method='hybrid', coarse=64)
    sim.advance(100000)
    assert not sim.diverged and abs(sim.clamp_force() - params.preload) < 1e-6
