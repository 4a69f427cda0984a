"""The hybrid step (coarse steps where the model is smooth): its mechanics. Its agreement with
the fixed step on Table 1 rows is tested on ensembles in test_core_agreement.py."""

import numpy as np
import pytest

from bolt_vib_ros.core import BoltParameters, Simulator
from bolt_vib_ros.core.layouts import COUNTER, CYCLE, SAMPLE


def test_hybrid_takes_coarse_steps_where_smooth_and_keeps_statics():
    # Without vibration nothing switches: every step of the hybrid method must be coarse.
    params = BoltParameters(preload=30.0, accel_amplitude=0.0)
    sim = Simulator(params, method='hybrid', coarse=8)
    chunk = sim.advance(400000, decimation=1000)
    np.testing.assert_allclose(chunk.samples[:, SAMPLE.clamp_force], 30.0, atol=1e-6)
    assert sim.counters[COUNTER.steps] == 400000
    assert sim.counters[COUNTER.coarse_accepted] == 400000 / 8
    assert sim.counters[COUNTER.accepted] == 400000 / 8
    assert sim.counters[COUNTER.coarse_rejected] == 0
    assert np.all(chunk.cycles[:, CYCLE.stick_thread] == 1.0)


def test_hybrid_takes_coarse_steps_between_switches_under_vibration():
    # 750 m/s^2, 20 N: the trajectory switches about 100 times per 2 ms cycle
    # (docs/speed.md), so at most about 100 of a cycle's 250 blocks of 8 steps contain a
    # switch; more than half must be taken coarse, and every block is tried exactly once.
    sim = Simulator(BoltParameters(preload=20.0), method='hybrid', coarse=8)
    sim.advance(100000)
    k = sim.counters
    fails = k[COUNTER.coarse_rejected] + k[COUNTER.coarse_rejected_between]
    assert k[COUNTER.coarse_accepted] + fails == 100000 / 8
    assert k[COUNTER.coarse_accepted] > 0.5 * 100000 / 8
    assert k[COUNTER.accepted] - k[COUNTER.coarse_accepted] == 8 * fails
    assert k[COUNTER.steps] == 100000


def test_switch_that_opens_and_closes_inside_a_step_is_seen():
    # A switching function positive at both ends of a step with slopes -4 and +4 (unit
    # step): its cubic Hermite interpolant 0.9 - 4u + 4u^2 dips to -0.1 at u = 0.5, so a
    # contact opened and closed inside; with 1.1 instead of 0.9 it stays positive.
    from bolt_vib_ros.core.switches import hermite_crosses
    assert hermite_crosses(0.9, -4.0, 0.9, 4.0, 1.0)
    assert hermite_crosses(-0.9, 4.0, -0.9, -4.0, 1.0)
    assert not hermite_crosses(1.1, -4.0, 1.1, 4.0, 1.0)
    assert not hermite_crosses(1.0, 1.0, 2.0, 1.0, 1.0)
    assert not hermite_crosses(1.0, -1.0, -1.0, -1.0, 1.0)   # a plain crossing: the stages'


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
    # 20 N: max_stable_dt() = 19.7 us; the block is rounded down to it and to a power of two.
    assert params.max_stable_dt() == pytest.approx(19.73e-6, rel=1e-3)
    assert Simulator(params, dt=1e-6, method='hybrid').step_quantum == 8
    assert Simulator(params, dt=1e-6, method='hybrid', coarse=64).step_quantum == 16
    assert Simulator(params, dt=4e-6, method='hybrid').step_quantum == 4
    assert Simulator(params, dt=1e-5, method='hybrid').step_quantum == 1
    assert Simulator(params, dt=1e-6, method='hybrid', coarse=12).step_quantum == 8
    sim = Simulator(params.replace(accel_amplitude=0.0), dt=4e-6, method='hybrid', coarse=64)
    sim.advance(100000)
    assert not sim.diverged and abs(sim.clamp_force() - params.preload) < 1e-6


def test_counters_and_cycle_rows_match_the_per_step_samples_in_any_chunking():
    """The recorder books in locals and writes at contact changes and chunk ends (issue 20):
    read back from a sample per step (an independent count), the step counters, separations,
    transitions and the cycle means agree, also across chunks of 997 steps."""
    params = BoltParameters(preload=20.0, accel_amplitude=1000.0)
    sim = Simulator(params, method='fixed')
    chunks = [sim.advance(997, decimation=1) for _ in range(40)]
    samples = np.concatenate([c.samples for c in chunks])
    cycles = np.concatenate([c.cycles for c in chunks])
    thread = samples[:, SAMPLE.thread_mode]
    head = samples[:, SAMPLE.head_mode]
    base = samples[:, SAMPLE.base_normal_force] > 0.0
    k = sim.counters
    assert k[COUNTER.steps] == samples.shape[0] == 39880
    for name, mask in (('stick_thread', thread == 1), ('slip_thread', thread == 2),
                       ('stick_head', head == 1), ('slip_head', head == 2),
                       ('contact_thread', thread != 0), ('contact_head', head != 0),
                       ('contact_base', base)):
        assert k[COUNTER.index(name)] == np.count_nonzero(mask), name
    # The previous step before the first is 'touching, sticking' (Simulator.reset).
    prev_t, prev_h = np.r_[1.0, thread[:-1]], np.r_[1.0, head[:-1]]
    prev_b = np.r_[True, base[:-1]]
    opened = {'separations_thread': (thread == 0) & (prev_t != 0),
              'separations_head': (head == 0) & (prev_h != 0),
              'separations_base': ~base & prev_b,
              'transitions_thread': (thread != prev_t) & (thread != 0) & (prev_t != 0),
              'transitions_head': (head != prev_h) & (head != 0) & (prev_h != 0)}
    for name, mask in opened.items():
        assert k[COUNTER.index(name)] == np.count_nonzero(mask), name
    assert k[COUNTER.transitions_thread] + k[COUNTER.separations_head] > 0  # contacts change
    steps = int(round(params.period / sim.dt))
    clamp = samples[:cycles.shape[0] * steps, SAMPLE.clamp_force].reshape(-1, steps)
    np.testing.assert_allclose(cycles[:, CYCLE.mean_clamp_force], clamp.mean(axis=1),
                               rtol=1e-12)
    np.testing.assert_array_equal(cycles[:, CYCLE.min_clamp_force], clamp.min(axis=1))
    np.testing.assert_array_equal(cycles[:, CYCLE.max_clamp_force], clamp.max(axis=1))
    np.testing.assert_array_equal(cycles[:, CYCLE.stick_thread],
                                  (thread[:clamp.size] == 1).reshape(-1, steps).mean(axis=1))
