"""The shaker's modes as base-acceleration generators (bolt_vib_ros.core.excitation) and their
base motion on the integration grid (bolt_vib_ros.core.generated_base), no ROS.

Each mode is checked against a computation outside the generator: scipy.signal.welch and
scipy.stats for random (issue 18: +-3 dB in every 1/6-octave band of the profile, RMS within
5 %, mean within 1 % of RMS, kurtosis 3 +- 0.3), the zero crossings of the signal against
f0 2^(t rate / 60) for sweeps, the half-sine's closed-form peak, duration and velocity change
2 A T / pi, scipy's one-shot convolution for the random stream, and the base displacement
that the drift-free integrator of core.base_input makes of a long random run against its
closed-form RMS.
"""

import math

import numpy as np
import pytest
from scipy import integrate, signal, stats

from bolt_vib_ros.core.base_input import ACCEPTED, BaseInput
from bolt_vib_ros.core.generated_base import GeneratedBase
from bolt_vib_ros.core.excitation import (
    STANDARD_GRAVITY, ExcitationError, Psd, Random, Shock, Sine, SineOnRandom, Sweep,
    expected_rms, generator, parse_psd, parse_tones, profile_from_settings, statistics_period)

G2 = 9.80665 ** 2           # (m/s^2)^2 per g^2 (standard gravity, by hand)
#: The profile of the issue's example, in g^2/Hz (+6 dB/oct, flat, -4.8 dB/oct).
PROFILE = '20:0.01, 80:0.04, 350:0.04, 2000:0.0025 g2/Hz'
BREAKS = ((20.0, 0.01 * G2), (80.0, 0.04 * G2), (350.0, 0.04 * G2), (2000.0, 0.0025 * G2))
RATE = 10_000.0


def _target(f):
    """Target PSD in (m/s^2)^2/Hz at f (Hz), straight lines in log-log, written here."""
    for (f1, g1), (f2, g2) in zip(BREAKS, BREAKS[1:]):
        if f1 <= f <= f2:
            return g1 * (f / f1) ** (math.log(g2 / g1) / math.log(f2 / f1))
    return 0.0


def _target_mean_square(weight=lambda f: 1.0):
    """Integral of the target PSD (times ``weight``) by adaptive quadrature per segment."""
    return sum(integrate.quad(lambda f: _target(f) * weight(f), f1, f2, limit=200)[0]
               for (f1, _), (f2, _) in zip(BREAKS, BREAKS[1:]))


def _crossings(a, rate):
    """Times in s of the sign changes of ``a`` (linear interpolation between samples)."""
    s = np.signbit(a)
    i = np.nonzero(s[1:] != s[:-1])[0]
    return (i + a[i] / (a[i] - a[i + 1])) / rate


def _in_blocks(gen, total, rng, largest=5000):
    """``total`` samples of ``gen`` in blocks of random sizes (0 included) and the seams."""
    parts, seams, done = [], [], 0
    while done < total:
        n = min(int(rng.integers(0, largest)), total - done)
        parts.append(gen.block(n))
        done += n
        seams.append(done)
    return np.concatenate(parts), np.array(seams[:-1])


# ------------------------------------------------------------------------------- PSD


def test_psd_text_form_and_units():
    text = parse_psd(PROFILE)
    si = parse_psd('20:0.9617038422249999, 80:3.8468153689, 350:3.8468153689, '
                   '2000:0.24042596055625')
    assert text.frequencies == (20.0, 80.0, 350.0, 2000.0)
    np.testing.assert_allclose(text.levels, [b[1] for b in BREAKS], rtol=1e-15)
    np.testing.assert_allclose(si.levels, text.levels, rtol=1e-12)
    assert STANDARD_GRAVITY == 9.80665
    assert parse_psd('10:1,100:1 m2/s3') == parse_psd(' 10 : 1 , 100 : 1 ')


def test_psd_rms_and_levels_against_quadrature():
    psd = parse_psd(PROFILE)
    assert psd.mean_square == pytest.approx(_target_mean_square(), rel=1e-9)
    f = np.geomspace(20.0, 2000.0, 57)
    np.testing.assert_allclose(psd.level(f), [_target(x) for x in f], rtol=1e-12)
    assert psd.level([10.0, 2001.0]).tolist() == [0.0, 0.0]
    # +6 dB/oct below 80 Hz: the level doubles per octave (b = 1, by hand).
    assert psd.level(40.0) == pytest.approx(2 * psd.level(20.0), rel=1e-12)


@pytest.mark.parametrize('value, words', [
    ('20:0.01, 80:0.04, 60:0.04', ('frequencies must increase', '60 Hz')),
    ('20:0.01, 80:-0.04', ('level -0.04', 'above 0')),
    ('20:0.01, 80:0', ('level 0',)),
    ('20:0.01', ('at least 2',)),
    ('20:0.01, 80', ("breakpoint 2 '80'",)),
    ('20:0.01, 80:0.02 g/Hz', ("unit 'g/Hz'",)),
    (([20, 80], [0.01]), ('2 frequencies but 1 levels',)),
    ('0:0.01, 80:0.01', ('frequency 0 Hz',)),
    (20.0, ('must be a text',)),
])
def test_bad_psd_is_refused_naming_the_field(value, words):
    with pytest.raises(ExcitationError) as err:
        Psd(*value) if isinstance(value, tuple) else parse_psd(value)
    assert err.value.field == 'psd' and str(err.value).startswith('psd')
    for word in words:
        assert word in str(err.value)


# ---------------------------------------------------------------------------- random


def test_random_matches_its_psd_rms_mean_and_kurtosis():
    """60 s at 10 kHz, no clipping: the IEC 60068-2-64 tolerance in every 1/6-octave band."""
    gen = generator(Random(PROFILE, clip=0.0, seed=7), RATE)
    a = gen.block(int(60 * RATE))
    rms = math.sqrt(_target_mean_square())
    f, p = signal.welch(a, RATE, nperseg=int(2 * RATE))      # 0.5 Hz bins
    lo, bands = 20.0, 0
    while lo * 2 ** (1 / 6) <= 2000.0 * (1 + 1e-9):
        hi = lo * 2 ** (1 / 6)
        inside = (f >= lo) & (f < hi)
        target = integrate.quad(_target, lo, hi)[0] / (hi - lo)
        db = 10 * math.log10(p[inside].mean() / target)
        assert abs(db) <= 3.0, (lo, hi, db)
        lo, bands = hi, bands + 1
    assert bands == 39
    assert np.sqrt(np.mean(a ** 2)) == pytest.approx(rms, rel=0.05)
    assert abs(a.mean()) < 0.01 * rms
    assert stats.kurtosis(a, fisher=False) == pytest.approx(3.0, abs=0.3)
    assert gen.profile.rms == pytest.approx(rms, rel=1e-9)


def test_random_clipping_at_three_sigma():
    gen = generator(Random(PROFILE, clip=3.0, seed=3), RATE)
    a = gen.block(int(20 * RATE))
    sigma = math.sqrt(_target_mean_square())
    assert np.abs(a).max() == pytest.approx(3 * sigma, rel=1e-12)
    # Clipped: the Gaussian tail beyond 3 sigma, 2 (1 - Phi(3)) = 0.27 %.
    share = np.mean(np.abs(a) >= 3 * sigma * (1 - 1e-12))
    assert share == pytest.approx(2 * stats.norm.sf(3.0), rel=0.3)


def test_random_stream_is_the_one_shot_filter_of_its_white_noise():
    """The seams of the overlap-save frames: the streamed output equals scipy's one-shot
    convolution of the documented white noise (PCG64(seed) standard normal) with the FIR."""
    gen = generator(Random('50:1, 1000:1', clip=0.0, seed=11), 4000.0)
    taps = gen.taps
    a, _ = _in_blocks(gen, 100_000, np.random.default_rng(1))
    white = np.random.Generator(np.random.PCG64(11)).standard_normal(taps.size - 1 + a.size)
    expected = signal.fftconvolve(white, taps, mode='valid')
    np.testing.assert_allclose(a, expected, rtol=0, atol=1e-9 * np.abs(expected).max())


def test_random_seed_and_reset():
    one = generator(Random(PROFILE, seed=5), RATE)
    first = one.block(30_000)
    again = generator(Random(PROFILE, seed=5), RATE).block(30_000)
    other = generator(Random(PROFILE, seed=6), RATE).block(30_000)
    assert np.array_equal(first, again)
    assert not np.allclose(first, other)
    one.block(12_345)
    one.reset()
    assert one.samples == 0 and np.array_equal(one.block(30_000), first)


def test_random_displacement_through_the_base_integrator_does_not_drift():
    """60 s of random through core.base_input (f_c = 5 Hz): the base displacement is a
    stationary signal with the RMS of the closed form, sqrt(int G(f) |H(f)|^2 / (2 pi f)^4
    df) with |H|^2 = (1 + (f_c / f)^2)^-3 (base_input's high-pass), the same in the first
    and the last 10 s, with a mean near 0: no drift."""
    rate, seconds, dt, fc = 10_000.0, 60.0, 1.0e-5, 5.0
    base = GeneratedBase(generator(Random(PROFILE, seed=2), rate), fc)
    chunk = 1_000_000
    w = np.concatenate([base.fill(i * chunk * dt, dt, chunk)[0][:-1]
                        for i in range(int(seconds / dt) // chunk)])
    expected = math.sqrt(_target_mean_square(
        lambda f: (1 + (fc / f) ** 2) ** -3 / (2 * math.pi * f) ** 4))
    late = w[int(1.0 / dt):]                    # after the start-up transient (10 / omega_c)
    assert np.sqrt(np.mean(late ** 2)) == pytest.approx(expected, rel=0.05)
    tenth = int(10.0 / dt)
    for part in (late[:tenth], late[-tenth:]):
        assert np.sqrt(np.mean(part ** 2)) == pytest.approx(expected, rel=0.1)
    assert abs(late.mean()) < 0.01 * expected
    assert np.abs(late).max() < 6 * expected


# ----------------------------------------------------------------------------- sweeps


def test_log_sweep_follows_f0_two_to_the_rate_t_over_60():
    """Up 20 -> 500 Hz at 10 oct/min and back: half-periods between zero crossings give
    f0 2^(t rate / 60) (up) and f_stop 2^(-(t - T) rate / 60) (down) within 0.1 %; the end
    is a zero crossing; the reported frequency follows the formula."""
    rate, f0, f1, r = 20_000.0, 20.0, 500.0, 10.0
    gen = generator(Sweep(f0, f1, r, 9.81, back=True), rate)
    leg = 60 * math.log2(f1 / f0) / r               # 27.9 s each way
    reported = []
    parts = []
    for _ in range(int(2 * leg) + 2):
        parts.append(gen.block(int(rate)))
        reported.append((gen.time - 1 / rate, gen.frequency))
    a = np.concatenate(parts)
    tz = _crossings(a, rate)
    f_est = 0.5 / np.diff(tz)
    tm = 0.5 * (tz[1:] + tz[:-1])
    expected = np.where(tm < leg, f0 * 2 ** (tm * r / 60), f1 * 2 ** (-(tm - leg) * r / 60))
    # Not the turn-around half-period, nor the last one (held at 20 Hz to the zero crossing).
    away = (np.abs(tm - leg) > 0.01) & (tm < 2 * leg - 1 / f0)
    assert np.max(np.abs(f_est[away] / expected[away] - 1)) < 1e-3
    # The phase is continuous through the turn-around: crossing n lies where the phase of
    # the law, 2 pi int f dt, is n pi.
    s_, ln2 = r / 60, math.log(2)
    phase_up = 2 * math.pi * f0 * (2 ** (s_ * np.minimum(tz, leg)) - 1) / (s_ * ln2)
    phase_down = 2 * math.pi * f1 * (1 - 2 ** (-s_ * np.maximum(tz - leg, 0))) / (s_ * ln2)
    n = (phase_up + phase_down) / math.pi
    swept = tz < 2 * leg
    assert np.max(np.abs(n[swept] - np.arange(1, tz.size + 1)[swept])) * math.pi < 5e-3
    assert tz[-1] == pytest.approx(2 * leg, abs=1.0 / f0)     # ends at a zero crossing
    assert gen.finished and np.all(a[int((tz[-1] + 1e-3) * rate):] == 0.0)
    for t, f in reported:
        if t < 2 * leg - 0.1:
            want = f0 * 2 ** (t * r / 60) if t < leg else f1 * 2 ** (-(t - leg) * r / 60)
            assert f == pytest.approx(want, rel=1e-9)


def test_live_rate_change_keeps_the_phase():
    """At t_c = 3 s the rate goes from 20 to 5 oct/min: every zero crossing lies where the
    phase of the piecewise law (the integral of f0 2^(r1 t / 60), then f_c 2^(r2 (t - t_c)
    / 60)) is a multiple of pi, within 0.005 rad, before and after the change."""
    rate, f0, r1, r2, tc = 20_000.0, 50.0, 20.0, 5.0, 3.0
    gen = generator(Sweep(f0, 1000.0, r1, 10.0), rate)
    a1 = gen.block(int(tc * rate))
    gen.update(Sweep(f0, 1000.0, r2, 10.0))
    a2 = gen.block(int(3.0 * rate))
    tz = _crossings(np.concatenate([a1, a2]), rate)
    s1, s2, ln2 = r1 / 60, r2 / 60, math.log(2)
    fc = f0 * 2 ** (s1 * tc)

    def phase(t):
        before = 2 * math.pi * f0 * (2 ** (s1 * np.minimum(t, tc)) - 1) / (s1 * ln2)
        after = 2 * math.pi * fc * (2 ** (s2 * np.maximum(t - tc, 0)) - 1) / (s2 * ln2)
        return before + after

    n = phase(tz) / math.pi
    assert np.max(np.abs(n - np.round(n))) * math.pi < 5e-3
    assert np.array_equal(np.round(n), np.arange(1, tz.size + 1))    # none missed or extra
    assert gen.frequency == pytest.approx(fc * 2 ** (s2 * (3.0 - 1 / rate)), rel=1e-9)


def test_linear_sweep_and_down_direction():
    rate, r = 20_000.0, 50.0                 # 400 -> 100 Hz at 50 Hz/s, 6 s
    gen = generator(Sweep(400.0, 100.0, r, 1.0, law='linear'), rate)
    a = gen.block(int(7 * rate))
    tz = _crossings(a, rate)
    f_est, tm = 0.5 / np.diff(tz), 0.5 * (tz[1:] + tz[:-1])
    swept = tm < 6.0 - 0.01                 # then held at 100 Hz to the zero crossing
    assert np.max(np.abs(f_est[swept] / (400.0 - r * tm[swept]) - 1)) < 1e-3
    assert tz[-1] == pytest.approx(6.0, abs=0.01) and gen.finished


def test_constant_displacement_below_the_crossover():
    """20 -> 200 Hz, 10 m/s^2 above 50 Hz: below it the displacement amplitude is
    10 / (2 pi 50)^2 = 101.3 um (acceleration (2 pi f)^2 D), above it 10 m/s^2."""
    rate, amp, fx = 20_000.0, 10.0, 50.0
    sweep = Sweep(20.0, 200.0, 60.0, amp, crossover=fx)
    displacement = 10 / (2 * math.pi * 50) ** 2
    a = generator(sweep, rate).block(int(sweep.traverse_time(20.0, 200.0) * rate))
    f = 20.0 * 2 ** (np.arange(a.size) / rate)         # 1 oct/s
    envelope = np.minimum(amp, (2 * math.pi * f) ** 2 * displacement)
    assert np.all(np.abs(a) <= envelope * (1 + 1e-9))
    for lo in (22.0, 30.0, 45.0, 60.0, 150.0):
        hi = lo * 1.03                                 # one or two periods
        m = (f > lo) & (f < hi)
        want = amp if lo > fx else (2 * math.pi * hi) ** 2 * displacement
        assert np.abs(a[m]).max() == pytest.approx(want, rel=0.02 if lo < fx else 1e-3)


def test_sine_live_frequency_change_is_phase_continuous():
    rate = 8000.0
    gen = generator(Sine(2.0, 100.0), rate)
    a1 = gen.block(1234)
    gen.update(Sine(2.0, 170.0))
    a2 = gen.block(5000)
    k1 = np.arange(1234)
    np.testing.assert_allclose(a1, 2.0 * np.sin(2 * math.pi * 100.0 * k1 / rate), atol=1e-12)
    phi_c = 2 * math.pi * 100.0 * 1234 / rate
    k2 = np.arange(5000)
    np.testing.assert_allclose(a2, 2.0 * np.sin(phi_c + 2 * math.pi * 170.0 * k2 / rate),
                               atol=1e-9)


# ------------------------------------------------------------------------------ shock


def test_half_sine_peak_duration_and_velocity_change():
    """500 m/s^2, 11 ms every 0.25 s at 20 kHz: each pulse's peak, duration (first to last
    non-zero sample plus one) and integral (2 A T / pi = 3.501 m/s) within 1 %."""
    rate, peak, dur, period = 20_000.0, 500.0, 0.011, 0.25
    gen = generator(Shock(peak, dur, period), rate)
    a = gen.block(int(1.0 * rate))
    nz = np.flatnonzero(a)
    pulses = np.split(nz, np.flatnonzero(np.diff(nz) > 1) + 1)
    assert len(pulses) == 4
    for j, idx in enumerate(pulses):
        assert idx[0] / rate == pytest.approx(j * period, abs=1.5 / rate)
        assert a[idx].max() == pytest.approx(peak, rel=0.01)
        assert (idx[-1] - idx[0] + 1) / rate == pytest.approx(dur, rel=0.01)
        assert a[idx].sum() / rate == pytest.approx(2 * peak * dur / math.pi, rel=0.01)


def test_single_shock_fires_once_and_reset_fires_it_again():
    gen = generator(Shock(100.0, 0.005), 10_000.0)
    a = gen.block(20_000)
    assert np.count_nonzero(a) == 49 and a.max() == pytest.approx(100.0, rel=1e-3)
    gen.update(Shock(200.0, 0.005))
    assert np.count_nonzero(gen.block(20_000)) == 0
    gen.reset()
    assert gen.block(200).max() == pytest.approx(200.0, rel=1e-3)


# ------------------------------------------------------------------------ sine on random


def test_sine_on_random_has_the_tone_on_the_profile():
    """A 700 Hz, 20 m/s^2 tone on the profile: Welch's PSD holds the tone's A^2 / 2 over its
    bins, the bands away from it stay within 3 dB of the random profile."""
    rate, f_tone, amp = RATE, 700.0, 20.0
    profile = SineOnRandom(Random(PROFILE, seed=4), (Sine(amp, f_tone),))
    a = generator(profile, rate).block(int(30 * rate))
    f, p = signal.welch(a, rate, nperseg=int(2 * rate))
    df = f[1] - f[0]
    near = np.abs(f - f_tone) <= 3.0
    tone_power = (p[near] - _target(f_tone)).sum() * df
    assert tone_power == pytest.approx(amp ** 2 / 2, rel=0.05)
    for lo, hi in ((100.0, 112.0), (300.0, 336.0), (1200.0, 1350.0)):
        inside = (f >= lo) & (f < hi)
        target = integrate.quad(_target, lo, hi)[0] / (hi - lo)
        assert abs(10 * math.log10(p[inside].mean() / target)) < 3.0
    assert expected_rms(profile) == pytest.approx(
        math.sqrt(_target_mean_square() + amp ** 2 / 2), rel=1e-9)


# ------------------------------------------------------------------------------ seams


SEAM_CASES = {
    'sine': Sine(10.0, 123.0),
    'sweep': Sweep(20.0, 400.0, 120.0, 10.0, back=True, cycles=0, crossover=40.0),
    'random': Random(PROFILE, seed=9),
    'sine_on_random': SineOnRandom(Random(PROFILE, seed=9),
                                   (Sine(5.0, 500.0), Sweep(30.0, 300.0, 60.0, 3.0))),
    'shock': Shock(300.0, 0.006, 0.05),
}


@pytest.mark.parametrize('mode', list(SEAM_CASES))
def test_blocks_of_any_size_give_the_same_samples_without_steps(mode):
    """Blocks of random sizes vs one block: bitwise equal; over 30 s (sweeps turning, the
    random's frames meeting) no step at a seam exceeds the signal's own largest step."""
    rate, total = RATE, int(30 * RATE)
    one = generator(SEAM_CASES[mode], rate).block(total)
    gen = generator(SEAM_CASES[mode], rate)
    many, seams = _in_blocks(gen, total, np.random.default_rng(42))
    assert np.array_equal(one, many)
    seams = set(seams.tolist())
    inner = getattr(getattr(gen, '_random', gen), '_new', None)
    if inner:                                     # the overlap-save frame boundaries
        seams |= set(range(inner, total, inner))
    seams = np.array(sorted(s for s in seams if 0 < s < total))
    steps = np.abs(np.diff(one))
    at_seams = np.zeros(steps.size, bool)
    at_seams[seams - 1] = True
    assert steps[at_seams].max() <= steps[~at_seams].max()
    if mode != 'shock':             # mostly zeros: the seam steps have no spread to compare
        assert steps[at_seams].std() < 1.5 * steps[~at_seams].std()


# ------------------------------------------------------------------------- validation


@pytest.mark.parametrize('make, field, words', [
    (lambda: Sine(-1.0, 100.0), 'sine.amplitude', 'at least 0'),
    (lambda: generator(Sine(1.0, 4500.0), 10_000.0), 'sine.frequency', '4000 Hz'),
    (lambda: Sweep(100.0, 100.0, 1.0, 1.0), 'sweep.stop', 'must differ'),
    (lambda: Sweep(100.0, 1000.0, 0.0, 1.0), 'sweep.rate', 'oct/min'),
    (lambda: Sweep(100.0, 1000.0, 1.0, 1.0, law='exp'), 'sweep.law', "'log'"),
    (lambda: Sweep(100.0, 1000.0, 1.0, 1.0, cycles=-1), 'sweep.cycles', '>= 0'),
    (lambda: generator(Sweep(100.0, 5000.0, 1.0, 1.0), 10_000.0), 'sweep.stop', 'resolves'),
    (lambda: generator(Sweep(5000.0, 100.0, 1.0, 1.0), 10_000.0), 'sweep.start', 'resolves'),
    (lambda: generator(Random(PROFILE), 4000.0), 'psd', '2000 Hz is above'),
    (lambda: generator(Random('0.01:1, 10:1'), 10_000.0), 'psd', 'lowest frequency'),
    (lambda: Random(PROFILE, clip=1.0), 'random.clip', 'at least 2'),
    (lambda: Random(PROFILE, seed=-3), 'random.seed', '>= 0'),
    (lambda: Random('20:0.01, 10:0.02'), 'psd', 'must increase'),
    (lambda: generator(Shock(100.0, 5e-4), 10_000.0), 'shock.duration', '10 samples'),
    (lambda: Shock(100.0, 0.01, 0.005), 'shock.period', 'longer than'),
    (lambda: Shock(-5.0, 0.01), 'shock.peak', 'at least 0'),
    (lambda: SineOnRandom(Random(PROFILE), ()), 'sine_on_random.tones', 'at least one'),
    (lambda: generator(Sine(1.0, 10.0), 0.0), 'rate', 'above 0'),
    (lambda: generator(Sine(1.0, 10.0), 1e3).update(Sweep(1, 2, 1, 1)), 'profile', 'sine'),
    (lambda: statistics_period(Sine(1.0, 10.0), -1.0), 'statistics_period', 'at least 0'),
])
def test_bad_profiles_are_refused_naming_the_field(make, field, words):
    with pytest.raises(ExcitationError) as err:
        make()
    assert err.value.field == field and str(err.value).startswith(field), str(err.value)
    assert words in str(err.value), str(err.value)


def test_a_refused_update_keeps_the_generator_running():
    gen = generator(Sine(1.0, 100.0), 1000.0)
    gen.block(10)
    with pytest.raises(ExcitationError):
        gen.update(Sine(1.0, 450.0))
    assert gen.profile.frequency == 100.0 and gen.block(5).size == 5


# ------------------------------------------------------------------- statistics window


def test_statistics_period_per_mode():
    assert statistics_period(Sine(1.0, 500.0)) == pytest.approx(0.002)
    sweep = Sweep(20.0, 2000.0, 1.0, 1.0)
    assert statistics_period(sweep) == pytest.approx(1 / 20)
    assert statistics_period(sweep, frequency=400.0) == pytest.approx(1 / 400)
    # 10 periods of 20 Hz (0.5 s) beat 1 / (4 * 1980 Hz * 0.05^2) = 0.0505 s.
    assert statistics_period(Random(PROFILE)) == pytest.approx(0.5)
    # A narrow band: the RMS error bound wins, 1 / (4 * 10 Hz * 0.05^2) = 10 s.
    assert statistics_period(Random('1000:1, 1010:1')) == pytest.approx(10.0)
    sor = SineOnRandom(Random(PROFILE), (Sine(1.0, 10.0),))
    assert statistics_period(sor) == pytest.approx(1.0)     # 10 periods of the 10 Hz tone
    assert statistics_period(Shock(1.0, 0.01, 0.2)) == pytest.approx(0.2)
    assert statistics_period(Shock(1.0, 0.01)) == pytest.approx(0.1)
    assert statistics_period(Sine(1.0, 500.0), 0.25) == 0.25


@pytest.mark.parametrize('profile, window', [
    (Sine(3.0, 50.0), 1.0),
    (Shock(100.0, 0.01, 0.2), 2.0),
    (Shock(100.0, 0.01), 0.1),
])
def test_expected_rms_is_the_measured_rms_of_a_window(profile, window):
    rate = 20_000.0
    a = generator(profile, rate).block(int(window * rate))
    measured = math.sqrt(np.mean(a ** 2))
    assert expected_rms(profile, window) == pytest.approx(measured, rel=0.01)


# ------------------------------------------------------------------ generated base motion


def _fit(t, x, omega):
    """Amplitude of x ~ s sin(omega t) + c cos(omega t) + d (least squares)."""
    m = np.column_stack([np.sin(omega * t), np.cos(omega * t), np.ones_like(t)])
    (s, c, _), *_ = np.linalg.lstsq(m, x, rcond=None)
    return math.hypot(s, c)


def test_generated_sine_gives_the_base_motion_of_its_topic_samples():
    """A 500 Hz, 750 m/s^2 sine at 20 kHz through GeneratedBase (dt 1 us, chunks of any
    size): the same arrays as pushing the samples by hand into BaseInput; w'' is the sine
    (within 1e-3 of A), w has amplitude A / omega^2 times the high-pass gain."""
    rate, amp, f, dt, fc = 20_000.0, 750.0, 500.0, 1.0e-6, 5.0
    omega = 2 * math.pi * f
    base = GeneratedBase(generator(Sine(amp, f), rate), fc)
    rng = np.random.default_rng(3)
    parts = [[], [], []]
    total, done = 1_000_000, 0
    while done < total:
        n = min(int(rng.integers(1, 30_000)), total - done)
        for out, arr in zip(parts, base.fill(done * dt, dt, n)):
            out.append(arr[:-1])
        done += n
    w, wd, wdd = (np.concatenate(p) for p in parts)
    by_hand = BaseInput(fc)
    for k in range(int(total * dt * rate) + 4):
        assert by_hand.push(k / rate, amp * math.sin(omega * k / rate), 0.0) == ACCEPTED
    ref = by_hand.fill(0.0, dt, total)
    for got, want in zip((w, wd, wdd), ref):
        np.testing.assert_allclose(got, want[:-1], rtol=0, atol=1e-12 * np.abs(want).max())
    t = np.arange(total) * dt
    late = t > 0.6                      # after the high-pass transient (10 / omega_c)
    gain = (1 + (fc / f) ** 2) ** -1.5
    assert np.max(np.abs(wdd[late] - gain * amp * np.sin(omega * t[late] + 3 * math.atan(
        fc / f)))) < 1e-3 * amp
    assert _fit(t[late], w[late], omega) == pytest.approx(amp / omega ** 2 * gain, rel=2e-3)


def test_generated_base_restart_starts_at_rest_at_the_held_displacement():
    """A 200 m/s^2, 10 ms half-sine every 50 ms, high-pass 0.05 Hz (6 f_c T = 0.3 % of the
    pulse lost to it): after a restart the base starts at rest where it was held, the same
    first pulse reaches its peak in w'' and gives the velocity change 2 A T / pi in w'."""
    peak, dur = 200.0, 0.01
    base = GeneratedBase(generator(Shock(peak, dur, 0.05), 10_000.0), 0.05)
    base.fill(0.0, 1e-5, 10_000)
    w_now, v_now = base.w, base.wd
    assert w_now != 0.0
    assert base.restart() == (0.0, -v_now)
    w, wd, wdd = base.fill(0.1, 1e-5, 1500)
    assert w[0] == w_now and wd[0] == 0.0 and abs(wdd[0]) < 1e-12
    assert np.max(wdd) == pytest.approx(peak, rel=1e-2)
    assert wd[-1] == pytest.approx(2 * peak * dur / math.pi, rel=1e-2)


def test_generated_base_hold_and_resume_continue_the_sequence():
    """A sine held after 0.1 s (a pause) and resumed at 0.5 s: the base is still in between,
    then w'' goes on with the generator's sequence from the sample after those pushed
    ahead; take_rms gives each window's RMS (A / sqrt 2)."""
    rate, dt, amp = 10_000.0, 1e-5, 10.0
    gen = generator(Sine(amp, 50.0), rate)
    base = GeneratedBase(gen, 5.0)
    base.fill(0.0, dt, 10_000)
    assert base.take_rms() == pytest.approx(amp / math.sqrt(2), rel=0.01)
    dw, dv = base.end_segment()
    assert dw == 0.0 and base.wd == 0.0 and base.take_rms() is None
    k = gen.samples
    w, wd, wdd = base.fill(0.5, dt, 2000)
    assert w[0] == base.w_hold and wd[0] == 0.0
    np.testing.assert_allclose(wdd[0], amp * math.sin(2 * math.pi * 50.0 * k / rate),
                               atol=1e-9)
    assert base.t_start == pytest.approx(0.5 - k / rate)


# ------------------------------------------------------------------------- live changes


def test_random_live_changes():
    """Clipping alone changes nothing else; a PSD four times higher doubles the RMS."""
    plain = generator(Random(PROFILE, clip=0.0, seed=8), RATE)
    gen = generator(Random(PROFILE, clip=0.0, seed=8), RATE)
    assert np.array_equal(gen.block(50_000), plain.block(50_000))
    gen.update(Random(PROFILE, clip=2.5, seed=8))
    ref = plain.block(50_000)
    sigma = gen.profile.rms                 # checked against quadrature above
    np.testing.assert_array_equal(gen.block(50_000), np.clip(ref, -2.5 * sigma, 2.5 * sigma))
    louder = Psd(gen.profile.psd.frequencies, [4 * g for g in gen.profile.psd.levels])
    gen.update(Random(louder, clip=0.0, seed=8))
    a = gen.block(int(20 * RATE))
    assert np.sqrt(np.mean(a ** 2)) == pytest.approx(2 * sigma, rel=0.05)


def test_shock_live_period_change_lets_the_pulse_finish():
    """Period 0.1 -> 0.3 s in the middle of the second pulse: that pulse keeps its velocity
    change; the next one starts 0.3 s after it began."""
    rate, peak, dur = 20_000.0, 100.0, 0.02
    gen = generator(Shock(peak, dur, 0.1), rate)
    a1 = gen.block(int(0.11 * rate))
    gen.update(Shock(peak, dur, 0.3))
    a = np.concatenate([a1, gen.block(int(0.63 * rate))])
    nz = np.flatnonzero(a)
    pulses = np.split(nz, np.flatnonzero(np.diff(nz) > 1) + 1)
    starts = [idx[0] / rate for idx in pulses]
    assert starts == pytest.approx([0.0, 0.1, 0.4, 0.7], abs=1.5 / rate)
    for idx in pulses:
        assert a[idx].sum() / rate == pytest.approx(2 * peak * dur / math.pi, rel=0.01)


def test_sweep_live_stop_change_continues_from_the_current_frequency():
    rate = 20_000.0
    gen = generator(Sweep(100.0, 1000.0, 60.0, 1.0), rate)     # 1 oct/s
    gen.block(int(1.0 * rate))
    f_now = gen.frequency
    assert f_now == pytest.approx(200.0, rel=1e-3)
    gen.update(Sweep(100.0, 400.0, 60.0, 1.0))
    gen.block(int(0.5 * rate))
    assert gen.frequency == pytest.approx(f_now * 2 ** 0.5, rel=1e-3)
    gen.block(int(1.0 * rate))                          # reaches 400 Hz after 1 s
    assert gen.finished and gen.frequency == pytest.approx(400.0, rel=1e-3)


# ---------------------------------------------------------------------- node settings


SETTINGS = dict(excitation='sine', excitation_rate=20_000.0, accel_amplitude=750.0,
                frequency=500.0, statistics_period=0.0, sweep_start=20.0, sweep_stop=2000.0,
                sweep_rate=1.0, sweep_law='log', sweep_back=False, sweep_cycles=1,
                sweep_crossover=0.0, psd=PROFILE, random_clip=3.0, random_seed=0, tones='',
                shock_peak=500.0, shock_duration=0.011, shock_period=1.0)


def test_profile_from_settings_per_mode():
    assert profile_from_settings(dict(SETTINGS, excitation='topic')) is None
    assert profile_from_settings(SETTINGS) == Sine(750.0, 500.0)
    assert profile_from_settings(dict(SETTINGS, excitation='sweep', sweep_back=True)) == Sweep(
        20.0, 2000.0, 1.0, 750.0, back=True)
    assert profile_from_settings(dict(SETTINGS, excitation='random')) == Random(PROFILE)
    sor = profile_from_settings(dict(SETTINGS, excitation='sine_on_random', accel_amplitude=20.0,
                                     tones='1200:5, 1500:2.5'))
    assert sor == SineOnRandom(Random(PROFILE), (Sine(20.0, 500.0), Sine(5.0, 1200.0),
                                                 Sine(2.5, 1500.0)))
    assert profile_from_settings(dict(SETTINGS, excitation='shock')) == Shock(500.0, 0.011, 1.0)
    assert parse_tones('') == ()


@pytest.mark.parametrize('change, name, words', [
    (dict(excitation='sweep', sweep_stop=9000.0), 'sweep_stop', '8000 Hz'),
    (dict(excitation='sweep', sweep_rate=-1.0), 'sweep_rate', 'oct/min'),
    (dict(excitation='random', psd='20:0.01, 10:0.02'), 'psd', 'must increase'),
    (dict(excitation='random', random_clip=1.5), 'random_clip', 'at least 2'),
    (dict(excitation='sine_on_random', tones='100:1, 200'), 'tones', "tone 2 '200'"),
    (dict(excitation='sine_on_random', tones='100:-1'), 'tones', 'at least 0'),
    (dict(excitation='shock', shock_duration=1e-4), 'shock_duration', '10 samples'),
    (dict(excitation='shock', shock_period=0.01), 'shock_period', 'longer than'),
    (dict(frequency=9000.0), 'frequency', '8000 Hz'),
    (dict(excitation_rate=0.0), 'excitation_rate', 'above 0'),
    (dict(statistics_period=-1.0), 'statistics_period', 'at least 0'),
    (dict(excitation='pink'), 'excitation', "'pink'"),
])
def test_bad_settings_are_refused_naming_the_node_parameter(change, name, words):
    with pytest.raises(ExcitationError) as err:
        profile_from_settings(dict(SETTINGS, **change))
    assert err.value.field == name, str(err.value)
    assert str(err.value).split()[0].rstrip(':') == name, str(err.value)
    assert words in str(err.value), str(err.value)


def test_shock_two_live_changes_during_one_pulse_keep_it_whole():
    rate, peak, dur = 20_000.0, 100.0, 0.02
    gen = generator(Shock(peak, dur, 0.1), rate)
    parts = [gen.block(int(0.105 * rate))]
    gen.update(Shock(2 * peak, dur / 2, 0.2))
    parts.append(gen.block(int(0.005 * rate)))
    gen.update(Shock(3 * peak, dur, 0.25))
    parts.append(gen.block(int(0.3 * rate)))
    a = np.concatenate(parts)
    nz = np.flatnonzero(a)
    pulses = np.split(nz, np.flatnonzero(np.diff(nz) > 1) + 1)
    assert [idx[0] / rate for idx in pulses] == pytest.approx([0.0, 0.1, 0.35], abs=1.5 / rate)
    for idx, p in zip(pulses, (peak, peak, 3 * peak)):
        assert a[idx].sum() / rate == pytest.approx(2 * p * dur / math.pi, rel=0.01)


def test_sine_on_random_live_tone_change_keeps_the_random_part():
    rate, n = RATE, 8_000                   # the new sweep takes 1 s: 0.8 s of it
    random = Random(PROFILE, seed=12)
    alone = generator(random, rate).block(2 * n)
    gen = generator(SineOnRandom(random, (Sine(5.0, 300.0),)), rate)
    first = gen.block(n)
    gen.update(SineOnRandom(random, (Sine(5.0, 300.0), Sweep(100.0, 200.0, 60.0, 2.0))))
    second = gen.block(n)
    k = np.arange(2 * n)
    np.testing.assert_allclose(first - alone[:n], 5.0 * np.sin(2 * math.pi * 300.0 * k[:n] / rate),
                               atol=1e-9)
    tau = k[:n] / rate                                  # the new sweep starts at the change
    sweep = 2.0 * np.sin(2 * math.pi * 100.0 * np.expm1(math.log(2) * tau) / math.log(2))
    np.testing.assert_allclose(
        second - alone[n:], 5.0 * np.sin(2 * math.pi * 300.0 * k[n:] / rate) + sweep, atol=1e-8)


@pytest.mark.parametrize('profile', [Sine(10.0, 1234.5), Shock(100.0, 0.003, 0.0107)])
def test_ten_hours_in_the_samples_are_as_exact_as_at_the_start(profile):
    """Sample k depends on k only (sweeps: on k since the last turn-around): jumping the
    counter 10 h ahead, the sine keeps its phase to 1e-6 rad, the pulses their integral."""
    rate = 20_000.0
    k = int(10 * 3600 * rate)
    gen = generator(profile, rate)
    gen.samples = k
    late = gen.block(20_000)
    if isinstance(profile, Sine):
        shift = 2 * math.pi * profile.frequency * k / rate
        expected = profile.amplitude * np.sin(shift + 2 * math.pi * profile.frequency
                                              * np.arange(20_000) / rate)
        np.testing.assert_allclose(late, expected, atol=1e-6 * profile.amplitude)
        return
    nz = np.flatnonzero(late)
    pulses = np.split(nz, np.flatnonzero(np.diff(nz) > 1) + 1)
    full = [p for p in pulses if 0 < p[0] and p[-1] < late.size - 1]
    assert len(full) >= 90
    for idx in full:
        assert late[idx].sum() / rate == pytest.approx(2 * 100.0 * 0.003 / math.pi, rel=0.01)
