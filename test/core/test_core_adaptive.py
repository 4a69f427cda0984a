"""The adaptive Dormand-Prince kernel (core/adaptive.py) against the fixed-step reference."""

import numpy as np
import pytest

from bolt_vib_ros.core import BoltParameters, Simulator, simulate
from bolt_vib_ros.core.layouts import COUNTER, CYCLE, SAMPLE
from core_cases import fixed_reference


# Informative rows (issue 10, item 8): 20 N at 250 m/s^2 loosens by 3.1 N; 17 N at 750 m/s^2
# tightens by 6.6 N, and there the adaptive method at its default tolerances captures the
# wrong steady state (18.08 N against 23.57 N, docs/speed.md): a known failure, kept strict
# so that a fix shows up.
@pytest.mark.parametrize('preload, level, cycles', [
    (20.0, 250.0, 6000),
    pytest.param(17.0, 750.0, 4000, marks=[pytest.mark.slow, pytest.mark.xfail(
        strict=True, reason='adaptive misses the 17 N tightening, docs/speed.md')])])
def test_adaptive_matches_fixed_reference_on_informative_rows(preload, level, cycles):
    params = BoltParameters(preload=preload, accel_amplitude=level)
    ref = fixed_reference(preload, level, cycles)
    ada = simulate(params, cycles=cycles, dt=1e-6, method='adaptive', stop_when_settled=True)
    assert abs(ref.steady.clamp_force - preload) > 3.0
    assert abs(ada.steady.clamp_force - ref.steady.clamp_force) < 0.1


def test_adaptive_keeps_static_state_without_excitation():
    params = BoltParameters(preload=20.0, accel_amplitude=0.0)
    sim = Simulator(params, method='adaptive')
    chunk = sim.advance(20000, decimation=100)
    assert not chunk.diverged
    np.testing.assert_allclose(chunk.samples[:, SAMPLE.clamp_force], params.preload, atol=1e-6)
    np.testing.assert_allclose(chunk.cycles[:, CYCLE.mean_clamp_force], params.preload, atol=1e-6)


def test_adaptive_samples_uniform_in_time_and_counters_time_weighted():
    params = BoltParameters(preload=40.0)
    sim = Simulator(params, 1e-6, method='adaptive')
    chunks = [sim.advance(n, decimation=50) for n in (12345, 7655, 20000)]
    t = np.concatenate([c.samples[:, SAMPLE.t] for c in chunks])
    assert t.size == 40000 // 50
    np.testing.assert_allclose(np.diff(t), 50e-6, rtol=0, atol=1e-12)
    np.testing.assert_allclose(t[0], 50e-6, atol=1e-12)
    assert sum(c.steps for c in chunks) == 40000
    assert sum(c.cycles.shape[0] for c in chunks) == 20
    assert abs(sim.time - 0.04) < 1e-12
    # Time-weighted step counters: grid steps of simulated time, not kernel steps.
    assert abs(sim.counters[COUNTER.steps] - 40000) <= 1
    assert sim.counters[COUNTER.contact_head] <= sim.counters[COUNTER.steps]
    assert sim.counters[COUNTER.accepted] < 40000   # fewer accepted steps than the grid
