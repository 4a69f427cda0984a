"""The figures of docs/excitation.md: what the generators of core.excitation give, measured.

    PYTHONPATH=. .venv/bin/python scripts/excitation_figures.py

Random: the example profile's RMS, the FIR, and 60 s at 10 kHz (seed 7, no clipping)
against the profile (Welch, 1/6-octave bands), its RMS, mean and kurtosis, and the time
one simulated second takes to generate. Sweep: the largest deviation of the zero-crossing
frequency from f0 2^(t rate / 60). What the base integrator's high-pass (f_c) does to the
band edge of a PSD and to a half-sine.
"""

import math
import time

import numpy as np
from scipy import integrate, signal, stats

from bolt_vib_ros.core.excitation import Random, Sweep, generator, parse_psd

PROFILE = '20:0.01, 80:0.04, 350:0.04, 2000:0.0025 g2/Hz'
RATE = 10_000.0


def random_figures():
    psd = parse_psd(PROFILE)
    print(f'profile {PROFILE!r}: RMS {psd.rms:.4g} m/s^2 = {psd.rms / 9.80665:.4g} g')
    gen = generator(Random(psd, clip=0.0, seed=7), RATE)
    print(f'FIR at {RATE:g} Hz: {gen.taps.size} taps, frames of {gen._nfft} points giving '
          f'{gen._new} samples')
    started = time.perf_counter()
    a = gen.block(int(60 * RATE))
    took = time.perf_counter() - started
    print(f'60 s generated in {took:.3g} s ({took / 60 * 1e3:.3g} ms per simulated second)')
    f, p = signal.welch(a, RATE, nperseg=int(2 * RATE))
    lo, worst = psd.f_min, (0.0, 0.0)
    while lo * 2 ** (1 / 6) <= psd.f_max * (1 + 1e-9):
        hi = lo * 2 ** (1 / 6)
        inside = (f >= lo) & (f < hi)
        target = integrate.quad(lambda x: float(psd.level(x)), lo, hi)[0] / (hi - lo)
        db = 10 * math.log10(p[inside].mean() / target)
        worst = max(worst, (abs(db), lo), key=lambda w: w[0])
        lo = hi
    print(f'worst 1/6-octave band: {worst[0]:.2f} dB (band from {worst[1]:.4g} Hz)')
    rms = math.sqrt(np.mean(a ** 2))
    print(f'RMS {rms:.4g} m/s^2 ({100 * (rms / psd.rms - 1):+.2f} %), mean '
          f'{100 * a.mean() / psd.rms:+.3f} % of RMS, kurtosis '
          f'{stats.kurtosis(a, fisher=False):.3f}')


def sweep_figures():
    rate, f0, f1, r = 20_000.0, 20.0, 500.0, 10.0
    gen = generator(Sweep(f0, f1, r, 1.0), rate)
    a = gen.block(int((60 * math.log2(f1 / f0) / r) * rate))
    s = np.signbit(a)
    i = np.nonzero(s[1:] != s[:-1])[0]
    tz = (i + a[i] / (a[i] - a[i + 1])) / rate
    tm, f_est = 0.5 * (tz[1:] + tz[:-1]), 0.5 / np.diff(tz)
    err = np.max(np.abs(f_est / (f0 * 2 ** (tm * r / 60)) - 1))
    print(f'log sweep {f0:g}-{f1:g} Hz at {r:g} oct/min, {rate:g} Hz: zero-crossing '
          f'frequency within {100 * err:.3g} % of f0 2^(t rate/60)')


def highpass_figures(fc=5.0):
    for f in (20.0, 2 * fc):
        gain = (1 + (fc / f) ** 2) ** -1.5
        print(f'high-pass f_c = {fc:g} Hz at {f:g} Hz: {20 * math.log10(gain):.2f} dB')
    for t in (0.011, 0.006):
        print(f'half-sine of {1e3 * t:g} ms, f_c = {fc:g} Hz: about 6 f_c T = '
              f'{100 * 6 * fc * t:.0f} % of the peak lost; f_c for 1 %: '
              f'{0.01 / (6 * t):.2g} Hz')


if __name__ == '__main__':
    random_figures()
    sweep_figures()
    highpass_figures()
