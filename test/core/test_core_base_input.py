"""The drift-free base-acceleration integrator of the node (bolt_vib_ros.core.base_input), no ROS."""

import math

import numpy as np
import pytest

from bolt_vib_ros.core.base_input import (ACCEPTED, DROPPED_DUPLICATE, DROPPED_NONFINITE,
                                     DROPPED_OUT_OF_ORDER, BaseInput)

DT = 1.0e-6


def _feed(signal, rate, seconds, fc=5.0):
    bi = BaseInput(fc)
    n = int(seconds * rate) + 4
    for k in range(n):
        t = k / rate
        assert bi.push(t, signal(t), 0.0) == ACCEPTED
    return bi


def _fill(bi, seconds, chunk=10_000):
    out = [[], [], []]
    t = 0.0
    steps = int(round(seconds / DT))
    done = 0
    while done < steps:
        n = min(chunk, steps - done)
        arrays = bi.fill(t, DT, n)
        for o, a in zip(out, arrays):
            o.append(a[:-1])
        done += n
        t = done * DT
    return [np.concatenate(o) for o in out]


def _fit(t, x, omega):
    """Amplitude and phase of x ~ amp sin(omega t + phase)."""
    m = np.column_stack([np.sin(omega * t), np.cos(omega * t), np.ones_like(t)])
    (s, c, _), *_ = np.linalg.lstsq(m, x, rcond=None)
    return math.hypot(s, c), math.atan2(c, s)


def test_sine_gives_displacement_velocity_and_acceleration():
    a0, f = 750.0, 500.0
    omega = 2 * math.pi * f
    bi = _feed(lambda t: -a0 * math.sin(omega * t), 4000.0, 1.0)
    w, wd, wdd = _fill(bi, 1.0)
    t = np.arange(w.size) * DT
    late = t > 0.6
    lead = 3 * math.atan(5.0 / f)
    gain = (1 + (5.0 / f) ** 2) ** -1.5
    amp, phase = _fit(t[late], w[late], omega)
    assert amp == pytest.approx(a0 / omega ** 2 * gain, rel=2e-3)
    assert phase == pytest.approx(lead, abs=3e-3)
    amp, _ = _fit(t[late], wdd[late], omega)
    assert amp == pytest.approx(a0 * gain, rel=2e-3)
    # w, w' and w'' are derivatives of each other (one filter state).
    np.testing.assert_allclose(np.gradient(w, DT)[late][1:-1], wd[late][1:-1],
                               atol=1e-6 * np.abs(wd).max())
    np.testing.assert_allclose(np.gradient(wd, DT)[late][1:-1], wdd[late][1:-1],
                               atol=1e-4 * np.abs(wdd).max())
    # No drift: the mean displacement is nil after the start-up transient.
    assert abs(w[late].mean()) < 1e-3 * amp


def test_constant_acceleration_leaves_no_displacement():
    g = 9.81
    bi = _feed(lambda t: g, 2000.0, 2.0)
    w, wd, wdd = _fill(bi, 2.0, chunk=100_000)
    wc = 2 * math.pi * 5.0
    peak = 0.5 * 4 / wc ** 2 * math.exp(-2) * g        # max of g t^2 exp(-wc t) / 2
    assert np.abs(w).max() == pytest.approx(peak, rel=1e-3)
    assert abs(w[-1]) < 1e-3 * peak and abs(wd[-1]) < 1e-3 * peak * wc
    assert abs(wdd[-1]) < 1e-3 * g


@pytest.mark.parametrize('f, expected', [(5.0, 2 ** -1.5), (0.5, 1.0e-3)])
def test_low_frequencies_are_suppressed(f, expected):
    omega = 2 * math.pi * f
    seconds = 8.0 / f if f >= 1 else 12.0
    rate = 200.0
    bi = BaseInput(5.0)
    for k in range(int(seconds * rate) + 4):
        bi.push(k / rate, math.sin(omega * k / rate), 0.0)
    # A coarse grid is fine for this check (omega_c dt stays tiny).
    dt = 1.0e-4
    steps = int(seconds / dt)
    w, wd, wdd = bi.fill(0.0, dt, steps)
    t = np.arange(steps + 1) * dt
    late = t > seconds / 2
    amp, _ = _fit(t[late], wdd[late], omega)
    ratio = (1 + (5.0 / f) ** 2) ** -1.5
    assert amp == pytest.approx(ratio, rel=2e-2)
    assert ratio == pytest.approx(expected, rel=5e-2)


def test_chunking_does_not_change_the_result():
    omega = 2 * math.pi * 500.0
    one = _fill(_feed(lambda t: math.sin(omega * t), 3000.0, 0.05), 0.05, chunk=50_000)
    many = _fill(_feed(lambda t: math.sin(omega * t), 3000.0, 0.05), 0.05, chunk=777)
    for a, b in zip(one, many):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12 * np.abs(a).max())


def test_push_codes_horizon_hold_and_new_segment():
    bi = BaseInput(5.0, max_gap=0.5)
    assert bi.horizon() is None
    for k in range(5):
        assert bi.push(1.0 + k * 1e-3, 0.0, 1.0) == ACCEPTED
    assert bi.push(1.004, 1.0, 1.0) == DROPPED_DUPLICATE
    assert bi.push(1.002, 1.0, 1.0) == DROPPED_OUT_OF_ORDER
    assert bi.push(1.005, math.nan, 1.0) == DROPPED_NONFINITE
    assert bi.push(math.inf, 1.0, 1.0) == DROPPED_NONFINITE
    assert bi.horizon() == pytest.approx(1.002)        # two samples of look-ahead
    assert bi.offset == 0.0
    w, wd, wdd = bi.fill(1.0, DT, 2000)
    assert np.all(w == 0.0) and np.all(wdd == 0.0)
    bi.end_segment()
    assert not bi.live and bi.w == bi.w_hold and bi.wd == 0.0
    w, wd, wdd = bi.hold(10)
    assert np.all(wd == 0.0) and np.all(w == bi.w_hold)
    # After the hold the publisher restarts its stamps at 0: a new, re-anchored segment.
    assert bi.push(0.0, 1.0, 5.0) == ACCEPTED
    assert bi.offset == pytest.approx(5.0) and bi.segments == 2      # re-anchored


def test_segment_starting_later_holds_until_its_first_sample():
    bi = BaseInput(5.0)
    for k in range(10):
        bi.push(0.01 + k * 1e-3, 100.0, 0.0)
    w, wd, wdd = bi.fill(0.0, DT, 12_000)
    assert np.all(wdd[:10_000] == 0.0) and wdd[10_000] == pytest.approx(100.0)
    assert np.all(w[:10_001] == 0.0) and w[-1] > 0.0


def test_a_new_segment_starts_at_rest_at_the_held_displacement():
    """After a hold at w_hold = 76 um, a segment of zero acceleration starts with the base at
    rest there: w = w_hold, w' = 0 and w'' = 0 (the input) at the first boundary, no step.
    The only motion is the high-pass returning the held displacement to 0: it starts with
    the jerk -omega_c^3 w_hold (2.35 m/s^3 at 5 Hz), so |w''| stays below 2.35 t m/s^2 ...
    and w is back at 0 within 10 / omega_c plus a margin (1 s)."""
    w_hold = 76e-6
    wc = 2 * math.pi * 5.0
    bi = BaseInput(5.0)
    bi.w_hold = w_hold
    for k in range(1200):
        assert bi.push(k * 1e-3, 0.0, 0.0) == ACCEPTED
    w, wd, wdd = bi.fill(0.0, DT, 10_000)           # the first 10 ms
    assert w[0] == w_hold and wd[0] == 0.0 and abs(wdd[0]) < 1e-12, (w[0], wd[0], wdd[0])
    t = np.arange(w.size) * DT
    jerk = wc ** 3 * w_hold
    assert np.all(np.abs(wdd) <= 1.01 * jerk * t + 1e-12), np.max(np.abs(wdd) - jerk * t)
    assert np.max(np.abs(w - w_hold)) < jerk * 0.01 ** 3 / 6 * 1.01 + 1e-15
    steps = 1_000_000
    t0 = 0.01
    while steps > 0:
        n = min(100_000, steps)
        w, wd, wdd = bi.fill(t0, DT, n)
        t0 += n * DT
        steps -= n
    assert abs(w[-1]) < 1e-3 * w_hold and abs(wd[-1]) < 1e-6
