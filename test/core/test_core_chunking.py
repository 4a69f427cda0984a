"""Cycle statistics and samples do not depend on how simulated time is cut into chunks.

The node advances the simulator by what the pacer says is due: one block (the step quantum)
on an idle machine, much larger chunks when a loaded machine delays its ticks, always a
multiple of :attr:`Simulator.step_quantum` (sim/pacer.py and the base_accel follower in
sim/input.py round the steps down to it; a parameter change restarts the step grid). A
parameter change lands between two chunks. Whatever the cut, the rows must be the same bits:
otherwise the node's statistics would depend on the machine's load.
"""

import dataclasses
import math

import numpy as np
import pytest

from bolt_vib_ros.core import CYCLE, BoltParameters, Simulator

#: Steps per sample (1 kHz at dt = 1 us: the node's default publish_rate).
DECIMATION = 1000
#: One second of steps at dt = 1 us.
ONE_SECOND = 1_000_000


def history(fast_steps):
    """The parameter history of the node test that raises the frequency while running
    (test_sim_params.py): 500 Hz, then 1 Hz (a statistics cycle of 1 s that never ends),
    then 500 Hz again for ``fast_steps``; ``(parameters, steps)`` per segment, each a
    multiple of the step quantum (8)."""
    base = BoltParameters(preload=20.0)
    return [(base, 20_024), (dataclasses.replace(base, frequency=1.0), 30_016),
            (base, fast_steps)]


def change(sim, params):
    """A parameter change between chunks as the node applies it (sim/run.py, Run.apply):
    the new parameters, then bolt and component moved rigidly with the jump of the base."""
    w0, wd0, _ = sim.base_motion(sim.time)
    sim.set_params(params)
    w1, wd1, _ = sim.base_motion(sim.time)
    dw, dv = w1 - w0, wd1 - wd0
    sb, cb = math.sin(params.beta), math.cos(params.beta)
    sim.state[0:6] += (dw * sb, dw * cb, dw, dv * sb, dv * cb, dv)


def run(segments, chunk_size):
    """Cycles and samples of ``segments`` advanced in chunks of ``chunk_size(quantum)``
    steps (cut at each segment's end), and the simulator."""
    sim = Simulator(segments[0][0])
    cycles, samples = [], []
    for i, (params, steps) in enumerate(segments):
        if i:
            change(sim, params)
        assert steps % sim.step_quantum == 0
        left = steps
        while left:
            chunk = sim.advance(min(left, chunk_size(sim.step_quantum)), DECIMATION)
            assert not chunk.diverged
            cycles.append(chunk.cycles)
            samples.append(chunk.samples)
            left -= chunk.steps
    return np.concatenate(cycles), np.concatenate(samples), sim


@pytest.fixture(scope='module')
def by_the_second():
    """The whole history (1.30 s) in chunks of at most one second."""
    return run(history(1_250_000), lambda q: ONE_SECOND)


def test_one_block_chunks_give_the_same_bits_as_one_second_chunks(by_the_second):
    """The first 0.1 s (both changes) one block at a time, against the prefix of the run
    by the second: every row closed by then is the same bits."""
    cycles, samples, sim = run(history(49_960), lambda q: q)
    ref_cycles, ref_samples, _ = by_the_second
    assert sim.time == pytest.approx(0.1, abs=1e-9)
    assert cycles.shape[0] > 20 and samples.shape[0] == 100
    np.testing.assert_array_equal(cycles, ref_cycles[:cycles.shape[0]])
    np.testing.assert_array_equal(samples, ref_samples[:samples.shape[0]])


@pytest.mark.parametrize('seed', [1, 2])
def test_random_chunks_give_the_same_bits_as_one_second_chunks(by_the_second, seed):
    """Chunks of 1 to 4000 blocks (up to 32 ms: a tick delayed by load), the whole history."""
    rng = np.random.default_rng(seed)
    cycles, samples, sim = run(history(1_250_000), lambda q: q * int(rng.integers(1, 4001)))
    ref_cycles, ref_samples, ref_sim = by_the_second
    np.testing.assert_array_equal(cycles, ref_cycles)
    np.testing.assert_array_equal(samples, ref_samples)
    np.testing.assert_array_equal(sim.state, ref_sim.state)
    np.testing.assert_array_equal(sim.counters, ref_sim.counters)


def test_the_history_closes_one_cycle_per_period(by_the_second):
    """Hand count: 10 cycles of 2 ms in the first 20.024 ms; the 1 Hz cycle closes at the
    first step back at 500 Hz (50.040 ms + 1 us); then one per 2 ms from there: 624 in the
    1.25 s left (the 625th would end 1 us after the run)."""
    cycles, samples, _ = by_the_second
    assert cycles.shape[0] == 10 + 1 + 624
    np.testing.assert_array_equal(cycles[:, CYCLE.cycle], np.arange(cycles.shape[0]))
    np.testing.assert_allclose(cycles[:10, CYCLE.t_end], np.arange(1, 11) * 2e-3, atol=1e-12)
    assert cycles[10, CYCLE.t_end] == pytest.approx(0.050040 + 1e-6, abs=1e-12)
    np.testing.assert_allclose(cycles[11:, CYCLE.t_end], 0.050041 + np.arange(1, 625) * 2e-3,
                               atol=1e-9)
    assert samples.shape[0] == 1300
