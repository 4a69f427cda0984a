"""Statistics windows other than one excitation period (issue 18): ``Simulator.advance(period=)``
and ``simulate(excitation=...)``'s refusals and peak check."""

import numpy as np
import pytest

from bolt_vib_ros.core import CYCLE, BoltParameters, ParameterError
from bolt_vib_ros.core.excitation import ExcitationError, profile_from_settings
from bolt_vib_ros.core.parameters import defaults
from bolt_vib_ros.core.simulate import Simulator, simulate


def test_a_window_of_two_periods_averages_two_cycles():
    # The mean of a window of two periods is the mean of its two one-period windows (equal
    # lengths), the arithmetic of averages, whatever the kernel does inside.
    p = BoltParameters()
    one, two = Simulator(p, 1e-6), Simulator(p, 1e-6)
    n = 40 * 2000
    c1 = one.advance(n, 0).cycles[:, CYCLE.mean_clamp_force]
    c2 = two.advance(n, 0, period=2 * p.period).cycles[:, CYCLE.mean_clamp_force]
    assert c1.shape == (40,) and c2.shape == (20,)
    pairs = 0.5 * (c1[0::2] + c1[1::2])
    assert np.allclose(c2, pairs, rtol=0, atol=2e-4)
    with pytest.raises(ValueError, match='period'):
        two.advance(10, 0, period=0.0)


def test_topic_is_the_nodes_only():
    with pytest.raises(ParameterError, match="excitation 'topic'"):
        simulate(BoltParameters(), cycles=1, excitation={'excitation': 'topic'})


def test_a_profile_whose_peak_exceeds_the_integrator_is_refused():
    # A flat 5e4 m2/s3 over 3900 Hz: RMS sqrt(5e4 x 3900) = 13964 m/s^2; 6 sigma without
    # clipping is 8.4e4 (allowed), clipped at 8 sigma 1.1e5 (> 1e5: refused, naming psd).
    settings = dict(defaults(), excitation='random', psd='100:50000, 4000:50000')
    assert profile_from_settings(dict(settings, random_clip=0.0)).rms == pytest.approx(
        np.sqrt(5e4 * 3900))
    with pytest.raises(ExcitationError, match='^psd: .*100000 m/s') as info:
        profile_from_settings(dict(settings, random_clip=8.0))
    assert info.value.field == 'psd'


def test_push_many_is_push_one_by_one():
    # The generator's block path gives the integrator the same samples, bit for bit, as
    # push() one by one, and falls back to it for a block with a bad sample.
    from bolt_vib_ros.core.base_input import ACCEPTED, BaseInput
    rng = np.random.default_rng(3)
    t = 0.25 + np.arange(5000) / 20000.0
    a = rng.standard_normal(5000) * 50.0
    one, many = BaseInput(5.0, np.inf), BaseInput(5.0, np.inf)
    for k in range(5000):
        assert one.push(float(t[k]), float(a[k]), 0.25) == ACCEPTED
    for k in range(0, 5000, 700):
        assert many.push_many(t[k:k + 700], a[k:k + 700], 0.25) == ACCEPTED
    for x, y in zip(one.fill(0.25, 1e-6, 200000), many.fill(0.25, 1e-6, 200000)):
        assert np.array_equal(x, y)
    bad = a[:10].copy()
    bad[4] = np.nan
    fresh = BaseInput(5.0, np.inf)
    assert fresh.push_many(t[:10], bad, 0.0) != ACCEPTED and fresh.accepted == 9
