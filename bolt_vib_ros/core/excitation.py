"""The shaker's modes as base-acceleration generators: sine, swept sine, random, mixed, shock.

A *profile* (a frozen dataclass validated on construction, errors naming the field) says
what the base is given: :class:`Sine`, :class:`Sweep` (IEC 60068-2-6), :class:`Random` from a
one-sided :class:`Psd` (IEC 60068-2-64), :class:`SineOnRandom` (IEC 60068-2-80) or half-sine
:class:`Shock` pulses. :func:`generator` makes of it a generator at ``rate`` Hz: ``block(n)``
gives the next ``n`` base accelerations in m/s^2 (sample k at k / rate, bit for bit the same
whatever the blocks), ``reset()`` the same sequence again, ``update(profile)`` a live change
without a phase jump. Design reasons: docs/excitation.md.
"""

from dataclasses import dataclass
import math
from typing import ClassVar

import numpy as np

from bolt_vib_ros.core.base_input import MAX_ACCEL
from bolt_vib_ros.core.parameters import ParameterError

#: Standard gravity in m/s^2 (g^2/Hz levels are converted with it).
STANDARD_GRAVITY = 9.80665
#: Highest frequency a profile may hold, as a fraction of the generator rate: 0.8 of the
#: Nyquist frequency (at least 2.5 samples per period).
MAX_FRACTION = 0.4
#: Fewest samples a shock pulse may last (its sampled peak and integral stay within 1 %).
MIN_PULSE_SAMPLES = 10
#: FIR length of the random mode in samples per period of the PSD's lowest frequency
#: (the Hann window's main lobe is then an eighth of the lowest frequency wide).
TAPS_PER_PERIOD = 32
#: Longest FIR of the random mode (bounds the lowest PSD frequency at a given rate).
MAX_TAPS = 2 ** 20 + 1
#: FFT length of the random mode's overlap-save frames, in FIR lengths (rounded up to a
#: power of two): each frame gives FRAME_TAPS - 1 FIR lengths of new samples.
FRAME_TAPS = 4
#: Units of PSD levels and their factor to (m/s^2)^2/Hz (matched without case).
PSD_UNITS = {'m2/s3': 1.0, 'm^2/s^3': 1.0, '(m/s^2)^2/hz': 1.0, '(m/s2)2/hz': 1.0,
             'g2/hz': STANDARD_GRAVITY ** 2, 'g^2/hz': STANDARD_GRAVITY ** 2}
#: Relative random error of a window's RMS that :func:`statistics_period` allows for
#: random excitation (the window is at least 1 / (4 B eps^2) for a bandwidth B).
RMS_ERROR = 0.05
#: Periods of the lowest frequency a random window holds at least.
RANDOM_PERIODS = 10
#: Pulse durations a single shock's statistics window spans (the pulse and its ring-down).
SHOCK_WINDOW_DURATIONS = 10

_TWO_PI = 2.0 * math.pi


class ExcitationError(ParameterError):
    """A profile field the generator cannot use: ``field`` (qualified, e.g. ``'sweep.stop'``)
    and ``message``; the text is the field, then the message."""

    def __init__(self, field, message):
        super().__init__(f'{field} {message}' if message.startswith('= ')
                         else f'{field}: {message}')
        self.field, self.message = field, message


def _number(field, value, unit, low=None, low_open=False):
    """``value`` as a finite float not below ``low`` (or above it, ``low_open``)."""
    if not isinstance(value, (int, float, np.floating, np.integer)) or isinstance(value, bool):
        raise ExcitationError(field, f'must be a number in {unit}, got {value!r}')
    value = float(value)
    if not math.isfinite(value):
        raise ExcitationError(field, f'must be finite, got {value!r}')
    if low is not None and (value <= low if low_open else value < low):
        bound = 'above' if low_open else 'at least'
        raise ExcitationError(field, f'= {value:g} {unit} must be {bound} {low:g} {unit}')
    return value


def _numbers(profile, *fields):
    """Check and set the profile's numeric fields, each ``(name, unit, low, low_open)``
    (:func:`_number`'s bounds, optional), in this order."""
    for name, unit, *bounds in fields:
        _set(profile, name, _number(f'{profile.mode}.{name}', getattr(profile, name), unit,
                                    *bounds))


def _whole(field, value, note=''):
    """``value`` as an int >= 0 (a bool is refused)."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
        raise ExcitationError(field, f'must be a whole number >= 0{note}, got {value!r}')
    return int(value)


def _set(obj, name, value):
    object.__setattr__(obj, name, value)


def _resolved(field, frequency, rate):
    """Refuse a frequency above MAX_FRACTION of the generator rate."""
    top = MAX_FRACTION * rate
    if frequency > top:
        raise ExcitationError(
            field, f'{frequency:g} Hz is above what the generator rate resolves: at most '
            f'{MAX_FRACTION:g} x {rate:g} Hz = {top:g} Hz (0.8 of the Nyquist frequency)')


def _pairs(pieces, field, item, value, form):
    """The ``'frequency:value'`` texts ``pieces`` as float pairs; a malformed one is refused
    naming ``field`` and the piece (``item`` i, from 1) with the example ``form``."""
    pairs = []
    for i, piece in enumerate((p.strip() for p in pieces), 1):
        x, _, y = piece.partition(':')
        try:
            pairs.append((float(x), float(y)))
        except ValueError:
            raise ExcitationError(field, f'{item} {i} {piece!r} is not "frequency:{value}" '
                                  f'(form {form})') from None
    return pairs


# ---------------------------------------------------------------------------------- PSD


@dataclass(frozen=True)
class Psd:
    """One-sided acceleration PSD: ``levels`` in (m/s^2)^2/Hz (> 0: log-log) at the breakpoint
    ``frequencies`` in Hz (> 0, increasing), straight lines in log-log between, 0 outside."""

    frequencies: tuple
    levels: tuple

    def __post_init__(self):
        try:
            f = tuple(float(x) for x in self.frequencies)
            g = tuple(float(x) for x in self.levels)
        except (TypeError, ValueError):
            raise ExcitationError('psd', 'frequencies and levels must be lists of numbers, '
                                  f'got {self.frequencies!r} and {self.levels!r}') from None
        if len(f) != len(g):
            raise ExcitationError('psd', f'{len(f)} frequencies but {len(g)} levels')
        if len(f) < 2:
            raise ExcitationError('psd', f'needs at least 2 breakpoints, got {len(f)}')
        for i, (fi, gi) in enumerate(zip(f, g), 1):
            if not (math.isfinite(fi) and math.isfinite(gi)):
                raise ExcitationError('psd', f'breakpoint {i} ({fi:g} Hz, {gi:g}) is not finite')
            if fi <= 0.0:
                raise ExcitationError('psd', f'frequency {fi:g} Hz (breakpoint {i}) must be '
                                      'above 0 Hz')
            if gi <= 0.0:
                raise ExcitationError('psd', f'level {gi:g} (m/s^2)^2/Hz (breakpoint {i}) '
                                      'must be above 0 (log-log interpolation)')
            if i > 1 and fi <= f[i - 2]:
                raise ExcitationError('psd', f'frequencies must increase: {fi:g} Hz '
                                      f'(breakpoint {i}) after {f[i - 2]:g} Hz')
        _set(self, 'frequencies', f)
        _set(self, 'levels', g)

    @property
    def f_min(self):
        """Lowest breakpoint frequency in Hz."""
        return self.frequencies[0]

    @property
    def f_max(self):
        """Highest breakpoint frequency in Hz."""
        return self.frequencies[-1]

    def level(self, f):
        """Level in (m/s^2)^2/Hz at frequencies ``f`` (Hz; array), 0 outside the table."""
        f = np.asarray(f, dtype=float)
        out = np.zeros(f.shape)
        inside = (f >= self.f_min) & (f <= self.f_max)
        out[inside] = np.exp(np.interp(np.log(f[inside]), np.log(self.frequencies),
                                       np.log(self.levels)))
        return out

    @property
    def mean_square(self):
        """Integral of the PSD in (m/s^2)^2, exact for the power-law segments
        ``G = G_i (f / f_i)^b``."""
        total = 0.0
        slopes = np.diff(np.log(self.levels)) / np.diff(np.log(self.frequencies))
        for f1, f2, g1, b in zip(self.frequencies, self.frequencies[1:], self.levels, slopes):
            r = f2 / f1
            if abs(b + 1.0) < 1e-12:
                total += g1 * f1 * math.log(r)
            else:
                total += g1 * f1 / (b + 1.0) * (r ** (b + 1.0) - 1.0)
        return total

    @property
    def rms(self):
        """Overall RMS in m/s^2 (square root of :attr:`mean_square`)."""
        return math.sqrt(self.mean_square)


def parse_psd(text):
    """A :class:`Psd` from the text ``'f1:G1, f2:G2, ...'`` (Hz, level), optionally followed
    by a unit (:data:`PSD_UNITS`, default (m/s^2)^2/Hz) after a space, as
    ``'20:0.01, 80:0.04, 350:0.04, 2000:0.0025 g2/Hz'``. Errors name ``psd`` and what is
    wrong."""
    if not isinstance(text, str):
        raise ExcitationError('psd', f'must be a text like \'20:0.01, 2000:0.0025 g2/Hz\', '
                              f'got {text!r}')
    text, unit = text.strip(), 'm2/s3'
    parts = text.rsplit(None, 1)
    if len(parts) == 2 and ':' not in parts[1] and any(c.isalpha() for c in parts[1]):
        text, unit = parts
    factor = PSD_UNITS.get(unit.lower())
    if factor is None:
        raise ExcitationError('psd', f'unit {unit!r} is not one of '
                              f'{", ".join(sorted(set(PSD_UNITS)))}')
    pairs = _pairs(text.split(','), 'psd', 'breakpoint', 'level',
                   "'20:0.01, 80:0.04, 2000:0.0025 g2/Hz'")
    return Psd([f for f, _ in pairs], [g * factor for _, g in pairs])


# ------------------------------------------------------------------------------ profiles


@dataclass(frozen=True)
class Sine:
    """Sine ``a = amplitude sin(2 pi frequency t)``: amplitude in m/s^2 (>= 0), frequency in
    Hz (> 0)."""

    amplitude: float
    frequency: float
    mode: ClassVar[str] = 'sine'

    def __post_init__(self):
        _numbers(self, ('amplitude', 'm/s^2', 0.0), ('frequency', 'Hz', 0.0, True))

    def check(self, rate):
        """Refuse what ``rate`` (Hz) does not resolve."""
        _resolved('sine.frequency', self.frequency, rate)


@dataclass(frozen=True)
class Sweep:
    """Swept sine (IEC 60068-2-6): each of ``cycles`` cycles (0: endless) goes from ``start``
    to ``stop`` Hz (> 0, down if ``stop < start``), and back to ``start`` with ``back``; after
    the last the sine ends at its next zero crossing. ``rate`` (> 0) is in octaves per minute
    for ``law = 'log'`` (f = f_0 2^(rate t/60)), in Hz/s for ``'linear'``; ``amplitude`` in
    m/s^2, below ``crossover`` Hz (0: none) at the constant displacement
    ``amplitude / (2 pi crossover)^2``."""

    start: float
    stop: float
    rate: float
    amplitude: float
    law: str = 'log'
    back: bool = False
    cycles: int = 1
    crossover: float = 0.0
    mode: ClassVar[str] = 'sweep'

    def __post_init__(self):
        _numbers(self, ('start', 'Hz', 0.0, True), ('stop', 'Hz', 0.0, True))
        if self.stop == self.start:
            raise ExcitationError('sweep.stop', f'must differ from sweep.start '
                                  f'({self.start:g} Hz); for one frequency use the sine')
        if self.law not in ('log', 'linear'):
            raise ExcitationError('sweep.law', f"must be one of 'log', 'linear', got {self.law!r}")
        _numbers(self, ('rate', 'oct/min' if self.law == 'log' else 'Hz/s', 0.0, True),
                 ('amplitude', 'm/s^2', 0.0), ('crossover', 'Hz', 0.0))
        if not isinstance(self.back, bool):
            raise ExcitationError('sweep.back', f'must be true or false, got {self.back!r}')
        _set(self, 'cycles', _whole('sweep.cycles', self.cycles, ' (0: endless)'))

    def check(self, rate):
        """Refuse what ``rate`` (Hz) does not resolve."""
        field = 'sweep.stop' if self.stop > self.start else 'sweep.start'
        _resolved(field, max(self.start, self.stop), rate)

    def amplitude_at(self, f):
        """Acceleration amplitude in m/s^2 at frequencies ``f`` (Hz; array)."""
        f = np.asarray(f, dtype=float)
        if self.crossover <= 0.0:
            return np.full(f.shape, self.amplitude)
        return self.amplitude * np.minimum(1.0, (f / self.crossover) ** 2)

    def traverse_time(self, f_a, f_b):
        """Seconds from ``f_a`` to ``f_b`` (Hz) at this rate."""
        if self.law == 'log':
            return 60.0 * abs(math.log2(f_b / f_a)) / self.rate
        return abs(f_b - f_a) / self.rate


@dataclass(frozen=True)
class Random:
    """Gaussian random (IEC 60068-2-64) with the one-sided PSD ``psd`` (a :class:`Psd` or
    its text), clipped at ``clip`` standard deviations (0: none, else >= 2), from the white
    noise of ``seed`` (whole number >= 0: the same seed, the same run)."""

    psd: Psd
    clip: float = 3.0
    seed: int = 0
    mode: ClassVar[str] = 'random'

    def __post_init__(self):
        if not isinstance(self.psd, Psd):
            _set(self, 'psd', parse_psd(self.psd))
        _numbers(self, ('clip', 'sigma', 0.0))
        if 0.0 < self.clip < 2.0:
            raise ExcitationError('random.clip', f'= {self.clip:g} sigma clips the Gaussian '
                                  'away: give 0 (no clipping) or at least 2')
        _set(self, 'seed', _whole('random.seed', self.seed))

    def check(self, rate):
        """Refuse what ``rate`` (Hz) does not resolve, or a lowest frequency that would need
        an FIR longer than :data:`MAX_TAPS`."""
        _resolved('psd', self.psd.f_max, rate)
        lowest = TAPS_PER_PERIOD * rate / MAX_TAPS
        if self.psd.f_min < lowest:
            raise ExcitationError('psd', f'lowest frequency {self.psd.f_min:g} Hz is below '
                                  f'{lowest:g} Hz, the lowest a {rate:g} Hz generator resolves '
                                  '(lower the rate)')

    @property
    def rms(self):
        """RMS in m/s^2 of the PSD (before clipping)."""
        return self.psd.rms


@dataclass(frozen=True)
class SineOnRandom:
    """Sine-on-random (IEC 60068-2-80): the ``tones`` (one or more :class:`Sine` or
    :class:`Sweep`) added to the :class:`Random` profile ``random``."""

    random: Random
    tones: tuple
    mode: ClassVar[str] = 'sine_on_random'

    def __post_init__(self):
        if not isinstance(self.random, Random):
            raise ExcitationError('sine_on_random.random', f'must be a Random profile, got '
                                  f'{self.random!r}')
        tones = tuple(self.tones) if isinstance(self.tones, (list, tuple)) else (self.tones,)
        if not tones:
            raise ExcitationError('sine_on_random.tones', 'needs at least one tone')
        for tone in tones:
            if not isinstance(tone, (Sine, Sweep)):
                raise ExcitationError('sine_on_random.tones', 'must be Sine or Sweep '
                                      f'profiles, got {tone!r}')
        _set(self, 'tones', tones)

    def check(self, rate):
        """Refuse what ``rate`` (Hz) does not resolve."""
        for part in (self.random,) + self.tones:
            part.check(rate)


@dataclass(frozen=True)
class Shock:
    """Half-sine shock pulses ``peak sin(pi tau / duration)``, 0 <= tau <= duration: peak in
    m/s^2 (>= 0), duration T in s (> 0; the velocity change is 2 peak T / pi), period in s
    from one pulse's start to the next (> duration, 0 for a single pulse)."""

    peak: float
    duration: float
    period: float = 0.0
    mode: ClassVar[str] = 'shock'

    def __post_init__(self):
        _numbers(self, ('peak', 'm/s^2', 0.0), ('duration', 's', 0.0, True),
                 ('period', 's', 0.0))
        if 0.0 < self.period <= self.duration:
            raise ExcitationError('shock.period', f'= {self.period:g} s must be longer than '
                                  f'shock.duration ({self.duration:g} s), or 0 for a single '
                                  'pulse')

    def check(self, rate):
        """Refuse a pulse shorter than :data:`MIN_PULSE_SAMPLES` samples of ``rate``."""
        shortest = MIN_PULSE_SAMPLES / rate
        if self.duration < shortest:
            raise ExcitationError('shock.duration', f'= {self.duration:g} s is shorter than '
                                  f'{MIN_PULSE_SAMPLES} samples of the {rate:g} Hz generator '
                                  f'({shortest:g} s)')

    def pulse(self, tau, inside):
        """The pulse's acceleration in m/s^2 at ``tau`` s into it where ``inside``, else 0."""
        return np.where(inside, self.peak * np.sin(math.pi * tau / self.duration), 0.0)


#: Profile classes by mode name.
MODES = {cls.mode: cls for cls in (Sine, Sweep, Random, SineOnRandom, Shock)}


# ---------------------------------------------------------------------------- generators


def generator(profile, rate):
    """A stateful generator of ``profile`` at ``rate`` Hz (see the module docstring).

    :raises ExcitationError: if ``rate`` does not resolve the profile.
    """
    rate = _number('rate', rate, 'Hz', 0.0, True)
    gen = _GENERATORS.get(type(profile))
    if gen is None:
        raise ExcitationError('profile', f'must be one of {", ".join(MODES)}, got {profile!r}')
    return gen(profile, rate)


class _Generator:
    """Common part: the sample counter, ``block``, ``reset``, ``update``."""

    #: Instantaneous frequency in Hz of the last sample given (``None``: no single one).
    frequency = None
    #: Whether the profile has ended (the output stays 0).
    finished = False

    def __init__(self, profile, rate):
        profile.check(rate)
        self.profile = profile
        self.rate = rate
        #: Index of the next sample (samples given since the start or the last reset).
        self.samples = 0
        self.reset()

    @property
    def time(self):
        """Time in s of the next sample (``samples / rate``)."""
        return self.samples / self.rate

    def block(self, n):
        """The next ``n`` samples in m/s^2 (float64 array)."""
        n = int(n)
        if n < 0:
            raise ValueError(f'n = {n} must be >= 0')
        out = self._block(n)
        self.samples += n
        return out

    def reset(self):
        """Restart the same sequence (from sample 0, with the current profile)."""
        self.samples = 0
        self._start()

    def update(self, profile):
        """Change the profile live, from the next sample on (see docs/excitation.md)."""
        if type(profile) is not type(self.profile):
            raise ExcitationError('profile', f'a {self.profile.mode} generator takes a '
                                  f'{self.profile.mode} profile, got {profile!r}')
        profile.check(self.rate)
        old, self.profile = self.profile, profile
        self._update(old)


class SineGenerator(_Generator):
    """:class:`Sine`; a live change keeps the phase continuous."""

    def _start(self):
        self._k0, self._phi0 = self.samples, 0.0

    def _phase(self, k, f):
        """Phase in rad of sample ``k`` at ``f`` Hz since the last start or change."""
        return self._phi0 + _TWO_PI * f * ((k - self._k0) / self.rate)

    def _block(self, n):
        k = np.arange(self.samples, self.samples + n)
        return self.profile.amplitude * np.sin(self._phase(k, self.profile.frequency))

    def _update(self, old):
        self._k0, self._phi0 = self.samples, self._phase(self.samples, old.frequency) % _TWO_PI

    @property
    def frequency(self):
        return self.profile.frequency


class SweepGenerator(_Generator):
    """:class:`Sweep`; phase continuous through the sweep, turn-arounds and live changes.

    The phase is integrated exactly per *leg* (from a start, turn-around or live change): a
    leg begins at sample ``k0 + frac`` (``frac`` in [0, 1)) at frequency ``fa`` and phase
    ``phi0``, goes towards ``fb`` for ``span`` s, its phase ``phi0`` plus the closed-form
    integral of ``2 pi f`` over the time since, counted in whole samples.
    """

    def _start(self):
        p = self.profile
        self._cycle = 0         # sweep cycles completed
        self._outward = True    # start -> stop (False: stop -> start)
        self._tail = False      # after the last cycle, until the next zero crossing
        self.finished = False
        self.frequency = p.start
        self._leg(self.samples, 0.0, p.start, p.stop, 0.0)

    def _leg(self, k0, frac, fa, fb, phi0):
        p = self.profile
        self._k0, self._frac, self._fa, self._fb, self._phi0 = k0, frac, fa, fb, phi0
        self._span = p.traverse_time(fa, fb) if fa != fb else 0.0
        self._log = p.law == 'log'
        rate = p.rate / 60.0 if self._log else p.rate       # octaves/s or Hz/s
        self._rate = rate if fb > fa else -rate

    def _freq(self, tau):
        """Frequency in Hz at ``tau`` s into the leg."""
        if self._tail:
            return np.full(np.shape(tau), self._fa)
        if self._log:
            return self._fa * np.exp2(self._rate * tau)
        return self._fa + self._rate * tau

    def _phase(self, tau):
        """Phase in rad at ``tau`` s into the leg (exact integral of 2 pi f)."""
        if self._tail:
            return self._phi0 + _TWO_PI * self._fa * tau
        if self._log:
            # f_a (2^(s tau) - 1) / (s ln 2), with expm1 for small s tau.
            s = self._rate * math.log(2.0)
            return self._phi0 + _TWO_PI * self._fa * np.expm1(s * tau) / s
        return self._phi0 + _TWO_PI * (self._fa * tau + 0.5 * self._rate * tau * tau)

    def _tau(self, k):
        return ((k - self._k0) - self._frac) / self.rate

    def _block(self, n):
        out = np.zeros(n)
        k = np.arange(self.samples, self.samples + n)
        i = 0
        while i < n and not self.finished:
            tau = self._tau(k[i:])
            end = self._span
            if self._tail:
                # Until the phase reaches the next multiple of pi.
                target = math.ceil(self._phi0 / math.pi) * math.pi
                end = (target - self._phi0) / (_TWO_PI * self._fa)
            m = int(np.searchsorted(tau, end, side='left'))
            if m:
                f = self._freq(tau[:m])
                out[i:i + m] = self.profile.amplitude_at(f) * np.sin(self._phase(tau[:m]))
                self.frequency = float(f[-1])
            if m == n - i:
                break
            i += m
            self._next_leg(end)
        return out

    def _next_leg(self, end):
        """The leg ended ``end`` s after it began: the next leg, tail or the end."""
        if self._tail:
            self.finished = True
            return
        p = self.profile
        phi = float(self._phase(end)) % _TWO_PI
        at = self._k0 + self._frac + end * self.rate
        k0 = math.floor(at)
        frac = at - k0
        if p.back and self._outward:
            self._outward, fa, fb = False, self._fb, p.start
        else:
            self._cycle += 1
            self._outward = True
            self._tail = bool(p.cycles) and self._cycle >= p.cycles
            fa, fb = (self._fb, self._fb) if self._tail else (p.start, p.stop)
        self._leg(k0, frac, fa, fb, phi)

    def _update(self, old):
        if self.finished:
            return
        tau = self._tau(self.samples)       # the leg's law is still the old profile's
        f_now = float(self._freq(tau))
        phi = float(self._phase(tau)) % _TWO_PI
        if self._tail:
            self._leg(self.samples, 0.0, f_now, f_now, phi)
            return
        p = self.profile
        lo, hi = min(p.start, p.stop), max(p.start, p.stop)
        target = p.stop if self._outward else p.start
        self._leg(self.samples, 0.0, min(max(f_now, lo), hi), target, phi)


class RandomGenerator(_Generator):
    """:class:`Random`: white Gaussian noise of ``numpy.random.Generator(PCG64(seed))``
    through the PSD's FIR ``taps`` (:func:`design_fir`), by FFT overlap-save in fixed frames
    whatever the block sizes (the reasons: docs/excitation.md)."""

    def _start(self):
        self._rng = np.random.Generator(np.random.PCG64(self.profile.seed))
        self._realise()

    def _realise(self):
        """A new realisation from the next sample on: the FIR of the profile, its history
        drawn from the noise stream."""
        self.taps = design_fir(self.profile.psd, self.rate)
        ntaps = self.taps.size
        self._nfft = 1 << int(math.ceil(math.log2(FRAME_TAPS * ntaps)))
        self._new = self._nfft - ntaps + 1      # new samples per frame
        self._spectrum = np.fft.rfft(self.taps, self._nfft)
        self._history = self._rng.standard_normal(ntaps - 1)
        self._buffer = np.zeros(0)
        self._pos = 0

    def _block(self, n):
        while self._buffer.size - self._pos < n:      # one more overlap-save frame
            x = np.concatenate([self._history, self._rng.standard_normal(self._new)])
            self._history = x[self._new:]
            y = np.fft.irfft(np.fft.rfft(x) * self._spectrum, self._nfft)
            self._buffer = np.concatenate([self._buffer[self._pos:], y[self.taps.size - 1:]])
            self._pos = 0
        out = self._buffer[self._pos:self._pos + n].copy()
        self._pos += n
        if self.profile.clip > 0.0:
            level = self.profile.clip * self.profile.rms
            np.clip(out, -level, level, out=out)
        return out

    def _update(self, old):
        p = self.profile
        if p.psd == old.psd and p.seed == old.seed:
            return      # only the clipping changed: it applies from the next sample
        if p.seed != old.seed:
            self._rng = np.random.Generator(np.random.PCG64(p.seed))
        self._realise()


def design_fir(psd, rate):
    """FIR whose output from unit white noise has the one-sided PSD ``psd`` at ``rate`` Hz.

    White noise of variance 1 has the one-sided PSD 2 / rate, so the filter's gain is
    ``sqrt(G(f) rate / 2)``, sampled on firwin2's own grid (the log-log curve, 0 outside
    the table), windowed (Hann) over an odd length of :data:`TAPS_PER_PERIOD` periods of
    the lowest frequency, then scaled to give exactly the PSD's mean square.
    """
    # Imported here: scipy.signal is most of a node's start-up import and only the random
    # modes need it (docs/speed.md, "The warm start, by part").
    from scipy import signal

    ntaps = int(math.ceil(TAPS_PER_PERIOD * rate / psd.f_min)) | 1
    nfreqs = 1 + 2 ** int(math.ceil(math.log2(ntaps)))
    f = np.linspace(0.0, rate / 2.0, nfreqs)
    gain = np.sqrt(psd.level(f) * rate / 2.0)
    taps = signal.firwin2(ntaps, f, gain, nfreqs=nfreqs, window='hann', fs=rate)
    return taps * (psd.rms / math.sqrt(np.sum(taps * taps)))


class SineOnRandomGenerator(_Generator):
    """:class:`SineOnRandom`: the sum of a random and one tone generator per tone."""

    def _start(self):
        p = self.profile
        self._random = RandomGenerator(p.random, self.rate)
        self._tones = [generator(t, self.rate) for t in p.tones]

    def _block(self, n):
        out = self._random.block(n)
        for tone in self._tones:
            out += tone.block(n)
        return out

    def _update(self, old):
        p = self.profile
        self._random.update(p.random)
        if len(p.tones) == len(old.tones) and all(
                type(a) is type(b) for a, b in zip(p.tones, old.tones)):
            for gen, tone in zip(self._tones, p.tones):
                gen.update(tone)
            return
        self._tones = [generator(t, self.rate) for t in p.tones]
        for gen in self._tones:
            gen.samples = self.samples
            gen._start()

    @property
    def frequency(self):
        """Frequency in Hz of the first tone."""
        return self._tones[0].frequency


class ShockGenerator(_Generator):
    """:class:`Shock`: pulses start at ``origin + j period`` s; a live change lets a running
    pulse finish (docs/excitation.md, "Live changes")."""

    def _start(self):
        self._origin = self.time
        self._old = None        # (start s, profile) of a pulse running through a change
        self._fired = None      # start in s of the last pulse begun (None: none yet)

    def _block(self, n):
        t = np.arange(self.samples, self.samples + n) / self.rate
        out = np.zeros(n)
        if self._origin is not None:
            p, tau = self.profile, t - self._origin
            if p.period > 0.0:
                tau = tau - np.floor(tau / p.period) * p.period
            inside = (t >= self._origin) & (tau < p.duration)
            out = p.pulse(tau, inside)
            if inside.any():
                self._fired = float((t - tau)[inside][-1]) if p.period > 0.0 else self._origin
        if self._old is not None:
            start, p = self._old
            tau = t - start
            out = out + p.pulse(tau, (tau >= 0.0) & (tau < p.duration))
        return out

    def _update(self, old):
        p, now = self.profile, self.time
        running = None          # (start s, profile) of the pulse under way, if any
        if self._old is not None and now < self._old[0] + self._old[1].duration:
            running = self._old
        elif self._fired is not None and now < self._fired + old.duration:
            running = (self._fired, old)
        self._old = running
        if self._fired is None:
            return
        if p.period <= 0.0:
            self._origin = None
            return
        end = running[0] + running[1].duration if running else now
        self._origin = max(self._fired + p.period, end, now)


_GENERATORS = {Sine: SineGenerator, Sweep: SweepGenerator, Random: RandomGenerator,
               SineOnRandom: SineOnRandomGenerator, Shock: ShockGenerator}


# ------------------------------------------------------------------- node settings


#: Node parameter of a profile field where it is not the field with ``_`` for ``.``
#: (``'sweep.stop'``: ``sweep_stop``): :func:`profile_from_settings` names the parameter.
SETTING_OF_FIELD = {'rate': 'excitation_rate', 'sine.amplitude': 'accel_amplitude',
                    'sweep.amplitude': 'accel_amplitude', 'sine.frequency': 'frequency',
                    'sine_on_random.tones': 'tones'}


def parse_tones(text):
    """Sine tones from ``'f1:A1, f2:A2'`` (Hz, m/s^2 amplitude); ``''`` gives none.

    :raises ExcitationError: naming ``sine_on_random.tones``.
    """
    field = 'sine_on_random.tones'
    pairs = _pairs([p for p in str(text).split(',') if p.strip()], field, 'tone',
                   'amplitude', "'500:10, 1200:5', Hz and m/s^2")
    tones = []
    for i, (f, a) in enumerate(pairs, 1):
        try:
            tones.append(Sine(a, f))
        except ExcitationError as exc:
            raise ExcitationError(field, f'tone {i}: {exc}') from None
    return tuple(tones)


#: Peak of an unclipped random signal counted in its RMS (Gaussian: exceeded with a
#: probability of 2e-9 per sample).
UNCLIPPED_PEAK_SIGMA = 6.0


def peak(profile):
    """Largest base acceleration in m/s^2 the profile may give (a random part: the clipping
    level, unclipped :data:`UNCLIPPED_PEAK_SIGMA` RMS; sine-on-random: the sum of the parts)."""
    if isinstance(profile, Random):
        return (profile.clip or UNCLIPPED_PEAK_SIGMA) * profile.rms
    if isinstance(profile, SineOnRandom):
        return peak(profile.random) + sum(peak(t) for t in profile.tones)
    return profile.peak if isinstance(profile, Shock) else profile.amplitude


def _check_peak(profile):
    """Refuse a profile whose peak exceeds what the base integrator accepts."""
    top = peak(profile)
    if top > MAX_ACCEL:
        field = {Random: 'psd', SineOnRandom: 'psd', Shock: 'shock.peak'}.get(
            type(profile), profile.mode + '.amplitude')
        raise ExcitationError(field, f'the base acceleration may reach {top:.6g} m/s^2 '
                              f'(clip or {UNCLIPPED_PEAK_SIGMA:g} x RMS, plus the tones), above '
                              f'the {MAX_ACCEL:g} m/s^2 the base integrator accepts')


def profile_from_settings(settings):
    """The profile of the node's settings ``{name: value}`` (``excitation`` one of
    :data:`MODES`), checked at ``excitation_rate``; ``None`` for ``'topic'``. The first tone
    is ``accel_amplitude`` at ``frequency``, more in ``tones`` (:func:`parse_tones`).

    :raises ExcitationError: whose ``field`` and message name the node parameter.
    """
    s = settings
    try:
        mode = s['excitation']
        if mode == 'topic':
            return None
        rate = _number('rate', s['excitation_rate'], 'Hz', 0.0, True)
        if mode == 'sine':
            profile = Sine(s['accel_amplitude'], s['frequency'])
        elif mode == 'sweep':
            profile = Sweep(s['sweep_start'], s['sweep_stop'], s['sweep_rate'],
                            s['accel_amplitude'], s['sweep_law'], s['sweep_back'],
                            s['sweep_cycles'], s['sweep_crossover'])
        elif mode in ('random', 'sine_on_random'):
            profile = Random(parse_psd(s['psd']), s['random_clip'], s['random_seed'])
            if mode == 'sine_on_random':
                profile = SineOnRandom(profile, (Sine(s['accel_amplitude'], s['frequency']),)
                                       + parse_tones(s.get('tones', '')))
        elif mode == 'shock':
            profile = Shock(s['shock_peak'], s['shock_duration'], s['shock_period'])
        else:
            raise ExcitationError('excitation', f'must be one of topic, {", ".join(MODES)}, '
                                  f'got {mode!r}')
        profile.check(rate)
        _check_peak(profile)
        statistics_period(profile, s.get('statistics_period', 0.0))
        return profile
    except ExcitationError as exc:
        name = SETTING_OF_FIELD.get(exc.field, exc.field.replace('.', '_'))
        raise ExcitationError(name, exc.message) from None


# -------------------------------------------------------------------- statistics window


def statistics_period(profile, requested=0.0, frequency=None):
    """Window in s of the per-window statistics for ``profile``: ``requested`` if > 0, else
    the mode's own (docs/excitation.md, "The statistics window"), a sweep's one period at
    ``frequency`` Hz (default the start)."""
    requested = _number('statistics_period', requested, 's', 0.0)
    if requested > 0.0:
        return requested
    if isinstance(profile, Sine):
        return 1.0 / profile.frequency
    if isinstance(profile, Sweep):
        return 1.0 / (profile.start if frequency is None else float(frequency))
    if isinstance(profile, Shock):
        return profile.period if profile.period > 0.0 else (
            SHOCK_WINDOW_DURATIONS * profile.duration)
    mixed = isinstance(profile, SineOnRandom)
    psd = (profile.random if mixed else profile).psd
    f_low = min([psd.f_min] + [t.frequency if isinstance(t, Sine) else min(t.start, t.stop)
                               for t in (profile.tones if mixed else ())])
    band = psd.f_max - psd.f_min
    return max(RANDOM_PERIODS / f_low, 1.0 / (4.0 * band * RMS_ERROR ** 2))


def expected_rms(profile, window=None, frequency=None):
    """RMS in m/s^2 the base acceleration should show over a statistics window of ``window``
    s (a single shock's; default :func:`statistics_period`), a sweep's at ``frequency`` Hz
    (default the start); a random part's before clipping."""
    if isinstance(profile, Sine):
        return profile.amplitude / math.sqrt(2.0)
    if isinstance(profile, Sweep):
        f = profile.start if frequency is None else frequency
        return float(profile.amplitude_at(f)) / math.sqrt(2.0)
    if isinstance(profile, Random):
        return profile.rms
    if isinstance(profile, SineOnRandom):
        return math.sqrt(profile.random.rms ** 2 + sum(
            expected_rms(t) ** 2 for t in profile.tones))
    span = profile.period if profile.period > 0.0 else (window or statistics_period(profile))
    return profile.peak * math.sqrt(profile.duration / (2.0 * span))


__all__ = ['ExcitationError', 'Psd', 'parse_psd', 'Sine', 'Sweep', 'Random', 'SineOnRandom',
           'Shock', 'MODES', 'generator', 'design_fir', 'statistics_period', 'expected_rms',
           'STANDARD_GRAVITY', 'parse_tones', 'profile_from_settings',
           'SETTING_OF_FIELD']
