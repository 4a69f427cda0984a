"""The one table of parameters, and the validated model parameter set.

Every model and run setting is declared once, in :data:`PARAMETER_TABLE`: the ROS node
declares its parameters from it and :class:`BoltParameters` validates against it, so the two
cannot disagree. The model defaults are section 3 of Basava & Hess, 750 m/s^2 and P = 20 N.
"""

from dataclasses import dataclass, fields, make_dataclass, replace
import math

import numpy as np

from bolt_vib_ros.core.layouts import PARAMETER


@dataclass(frozen=True)
class ParameterSpec:
    """One row of the parameter table.

    The type of ``default`` is the parameter's; ``unit`` is SI ('' for none); ``description``
    is the line of ``ros2 param describe``; ``low``/``high`` bound numbers (``low`` excluded
    if ``low_open``) and ``choices`` text; ``runtime``: may change while the node runs;
    ``group``: 'model' (a :class:`BoltParameters` field), 'run' (dt), 'excitation' or 'node'.
    """

    name: str
    default: object
    unit: str
    description: str
    low: float = None
    high: float = None
    choices: tuple = None
    runtime: bool = True
    group: str = 'model'
    low_open: bool = False

    def range_text(self):
        """Return the allowed range as text, e.g. ``'(0, 100] kg'``."""
        if self.choices is not None:
            return 'one of ' + ', '.join(repr(c) for c in self.choices)
        if self.low is None and self.high is None:
            return 'any'
        left = '(' if self.low_open else '['
        unit = (' ' + self.unit) if self.unit else ''
        return f'{left}{self.low:g}, {self.high:g}]{unit}'

    def check(self, value):
        """Return ``None`` if ``value`` is allowed, else a reason (text)."""
        kind = type(self.default)
        if kind in (bool, str):
            if not isinstance(value, kind):
                what = 'a boolean' if kind is bool else 'text'
                return f'{self.name} must be {what}, got {value!r}'
            if self.choices is not None and value not in self.choices:
                return f'{self.name} must be {self.range_text()}, got {value!r}'
            return None
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return f'{self.name} must be a number in {self.unit or "1"}, got {value!r}'
        value = float(value)
        if not math.isfinite(value):
            return f'{self.name} must be finite, got {value!r}'
        too_low = self.low is not None and (
            value <= self.low if self.low_open else value < self.low)
        too_high = self.high is not None and value > self.high
        if too_low or too_high:
            shown = f'{value:g}'
            if float(shown) != value:       # 0.0004999999999999999 is not "0.0005"
                shown = repr(value)
            return f'{self.name} = {shown} is outside the allowed range {self.range_text()}'
        return None


#: Values of ``excitation``; ``'topic'`` (base_accel messages) exists in the ROS node only.
EXCITATIONS = ('sine', 'sweep', 'random', 'sine_on_random', 'shock', 'topic')


_spec = ParameterSpec


#: The model and integration rows, in declaration order (each node declares its own rows in
#: its interface module, e.g. :mod:`bolt_vib_ros.sim.interface`).
PARAMETER_TABLE = (
    # Load case.
    _spec('preload', 20.0, 'N', 'initial pre-load P of the joint (eq 9); a change re-tightens '
          'the joint to the new pre-load', 0.1, 1000.0),
    _spec('accel_amplitude', 750.0, 'm/s^2', 'base acceleration amplitude A = omega^2 w_0 of '
          'the sine excitation (w = w_0 sin(omega t))', 0.0, 20000.0),
    _spec('frequency', 500.0, 'Hz', 'excitation frequency f = omega / (2 pi); also the length '
          'of one statistics cycle', 1.0, 10000.0),
    _spec('v_min', 1.0e-4, 'm/s', 'Karnopp dead-zone half width v_min (eqs 10-19)',
          1.0e-12, 1.0e-1),
    # Masses.
    _spec('m_b', 0.0096, 'kg', 'bolt mass m_b', 0.0, 100.0, low_open=True),
    _spec('m_c', 0.049, 'kg', 'clamped component mass m_c', 0.0, 100.0, low_open=True),
    # Contact stiffness and damping (N = penetration * (k + c * penetration rate)).
    _spec('k_h', 2.025e7, 'N/m', 'bolt head / component contact stiffness k_h', 0.0, 1.0e11,
          low_open=True),
    _spec('k_i', 7.578e4, 'N/m', 'component / base contact stiffness k_i', 0.0, 1.0e11,
          low_open=True),
    _spec('k_t', 2.80e7, 'N/m', 'thread contact stiffness k_t', 0.0, 1.0e11, low_open=True),
    _spec('c_h', 8.0e6, 'N s/m^2', 'bolt head contact damping c_h (non-linear: force '
          'penetration * c_h * rate)', 0.0, 1.0e11),
    _spec('c_i', 1.80e4, 'N s/m^2', 'component / base contact damping c_i (non-linear)',
          0.0, 1.0e11),
    _spec('c_t', 1.3e8, 'N s/m^2', 'thread contact damping c_t (non-linear)', 0.0, 1.0e11),
    # Friction.
    _spec('mu_h', 0.2, '', 'bolt head sliding friction coefficient mu_h', 0.0, 2.0),
    _spec('mu_t', 0.2, '', 'thread sliding friction coefficient mu_t', 0.0, 2.0),
    _spec('mu_hs', 0.22, '', 'bolt head static (breakaway) friction coefficient mu_hs',
          0.0, 2.0),
    _spec('mu_ts', 0.22, '', 'thread static (breakaway) friction coefficient mu_ts', 0.0, 2.0),
    # Geometry and gravity.
    _spec('r_p', 3.17e-3, 'm', 'pitch radius r_p (twist theta = x / r_p)', 0.0, 1.0,
          low_open=True),
    _spec('beta', 0.05, 'rad', 'thread lead angle beta', 0.0, 0.5, low_open=True),
    _spec('d_o', 1.5e-5, 'm', 'thread clearance d_o without pre-load (gap to the lower '
          'flank)', 0.0, 1.0e-2),
    _spec('g', 9.81, 'm/s^2', 'gravitational acceleration g (along the bolt axis, towards '
          'the base)', 0.0, 100.0),
    # Transcription choices (see docs/model.md).
    _spec('deflection_model', 'paper', '', "'paper': eq 9 re-evaluated with the current x "
          "and w at every evaluation and F_c = k_i delta_i (reproduces Table 1); 'frozen': "
          'static deflections fixed at the pre-loaded state and F_c = k_i (w + delta_i - z)',
          choices=('paper', 'frozen')),
    _spec('thread_slip_coefficient', 'mu_t', '', "coefficient used in eq 17 for thread "
          "sliding: 'mu_t' (the text's sliding coefficient) or 'mu_ts' (as eq 17 prints it)",
          choices=('mu_t', 'mu_ts')),
    _spec('initial_motion', 'rest', '', "initial condition (not stated in the paper): 'rest' "
          "(bolt and component at rest, x = y = z = 0, while the base starts moving) or 'base' "
          '(bolt and component moving with the base at t = 0)', choices=('rest', 'base')),
    _spec('lower_flank_friction', True, '', 'whether the lower thread flank (reached across '
          'd_o, not written in the paper) carries Karnopp friction like the upper flank'),
    # Integration.
    _spec('dt', 1.0e-6, 's', 'integration time step (fifth-order Runge-Kutta grid; smooth '
          'stretches take 8 steps at once, docs/model.md); '
          'must also satisfy the stability bound of docs/model.md', 1.0e-9, 1.0e-4,
          group='run'),
    # Excitation: the shaker's modes (docs/excitation.md); sine, sweep and the first tone of
    # sine-on-random take accel_amplitude and frequency above.
    _spec('excitation', 'sine', '', "base excitation: 'sine' (analytic), 'sweep', 'random', "
          "'sine_on_random', 'shock' (generated, docs/excitation.md) or 'topic' (base_accel "
          'samples, the ROS node only)', choices=EXCITATIONS, group='excitation'),
    _spec('excitation_rate', 20000.0, 'Hz', 'sample rate of the generated base acceleration '
          '(sweep, random, sine_on_random, shock); at least 2.5, better 8, samples per period '
          'of the highest frequency', 1000.0, 200000.0, group='excitation'),
    _spec('statistics_period', 0.0, 's', 'length of one statistics window (cycle); 0: the '
          "mode's own (sine and sweep one period, random 10 periods of the lowest frequency, "
          'shock the repetition period), docs/excitation.md', 0.0, 3600.0, group='excitation'),
    _spec('sweep_start', 20.0, 'Hz', 'swept sine: frequency at the start of each cycle',
          0.1, 50000.0, group='excitation'),
    _spec('sweep_stop', 2000.0, 'Hz', 'swept sine: frequency at the end of each cycle (down if '
          'below sweep_start)', 0.1, 50000.0, group='excitation'),
    _spec('sweep_rate', 1.0, 'oct/min or Hz/s', 'swept sine: rate, octaves per minute (log) or '
          'Hz per second (linear)', 0.0, 1.0e6, group='excitation', low_open=True),
    _spec('sweep_law', 'log', '', "swept sine: 'log' (f = f_0 2^(rate t / 60)) or 'linear' "
          '(f = f_0 + rate t)', choices=('log', 'linear'), group='excitation'),
    _spec('sweep_back', False, '', 'swept sine: each cycle goes back to sweep_start (up and '
          'down)', group='excitation'),
    _spec('sweep_cycles', 0, '', 'swept sine: number of cycles, 0 endless; after the last the '
          'base is still', 0, 1000000, group='excitation'),
    _spec('sweep_crossover', 0.0, 'Hz', 'swept sine: below it constant displacement '
          'accel_amplitude / (2 pi crossover)^2; 0 none', 0.0, 50000.0, group='excitation'),
    _spec('psd', '20:0.01, 80:0.04, 350:0.04, 2000:0.0025 g2/Hz', '', 'random: the PSD '
          "breakpoints 'f:level, ...' (Hz), levels in m2/s3 or with ' g2/Hz' after them, "
          'straight lines in log-log between them', group='excitation'),
    _spec('random_clip', 3.0, 'sigma', 'random: clip at this many times the RMS; 0 none, else '
          '>= 2', 0.0, 20.0, group='excitation'),
    _spec('random_seed', 0, '', 'random: seed of the Gaussian noise (the same seed, the same '
          'samples; ~/reset restarts the sequence)', 0, 2 ** 31 - 1, group='excitation'),
    _spec('tones', '', '', "sine_on_random: more sine tones 'f:A, ...' (Hz, m/s^2) besides "
          'accel_amplitude at frequency', group='excitation'),
    _spec('shock_peak', 500.0, 'm/s^2', 'shock: half-sine peak acceleration', 0.0, 1.0e5,
          group='excitation'),
    _spec('shock_duration', 0.011, 's', 'shock: half-sine duration T (at least 10 samples)',
          0.0, 10.0, group='excitation', low_open=True),
    _spec('shock_period', 0.0, 's', 'shock: pulse start to pulse start; 0: one pulse', 0.0,
          3600.0, group='excitation'),
)

#: Table rows by name.
PARAMETERS = {spec.name: spec for spec in PARAMETER_TABLE}

#: Names of the rows that shape the excitation (group 'excitation').
EXCITATION_NAMES = tuple(s.name for s in PARAMETER_TABLE if s.group == 'excitation')

#: Names of the model parameters that make up :class:`BoltParameters`.
MODEL_PARAMETER_NAMES = tuple(s.name for s in PARAMETER_TABLE if s.group == 'model')


class ParameterError(ValueError):
    """A parameter value that the model cannot use; the message names it and its range."""


class _ModelParameters:
    """Model parameters of the single-bolt assembly, SI units, paper defaults.

    One field per 'model' row of the table; keyword arguments change any of them, e.g.
    ``BoltParameters(preload=45.0)``; invalid values raise :class:`ParameterError` naming the
    parameter and its allowed range.
    """

    def __post_init__(self):
        for f in fields(self):
            value = getattr(self, f.name)
            reason = PARAMETERS[f.name].check(value)
            if reason is not None:
                raise ParameterError(reason)
            if isinstance(value, int) and not isinstance(value, bool):
                object.__setattr__(self, f.name, float(value))
        # The pre-loaded state must be a compression at every contact (eqs 7, 8).
        if self.preload <= self.m_c * self.g + self.m_b * self.g:
            raise ParameterError(
                f'preload = {self.preload:g} N must exceed the weight of bolt and component '
                f'(m_b + m_c) g = {(self.m_b + self.m_c) * self.g:g} N')

    def replace(self, **changes):
        """Return a copy with ``changes`` applied (validated)."""
        return replace(self, **changes)

    @property
    def omega(self):
        """Excitation angular frequency omega = 2 pi f in rad/s."""
        return 2.0 * math.pi * self.frequency

    @property
    def w0(self):
        """Base displacement amplitude w_0 = A / omega^2 in m."""
        return self.accel_amplitude / self.omega ** 2

    @property
    def period(self):
        """Excitation period 1 / f in s."""
        return 1.0 / self.frequency

    def max_stable_dt(self):
        """Largest step in s that the fifth-order Runge-Kutta method can survive.

        The stiffest motions are the bolt between thread and head, omega_b = sqrt((k_t + k_h)
        / m_b), and the component between head and base, omega_c = sqrt((k_h + k_i) / m_c).
        Dormand-Prince is stable for h |lambda| below about 3.3 on the imaginary axis; with
        the damping at the static deflections of the pre-loaded state at rest (eqs 7-9) as a
        real part (c delta / m) and a safety factor of 1/2: ``1.6 / (omega + c delta / m)``.
        """
        delta_i = self.preload / self.k_i
        delta_h = (self.k_i * delta_i - self.m_c * self.g) / self.k_h
        delta_t = (self.k_h * delta_h - self.m_b * self.g) / self.k_t * math.cos(self.beta)
        omega_b = math.sqrt((self.k_t + self.k_h) / self.m_b)
        omega_c = math.sqrt((self.k_h + self.k_i) / self.m_c)
        damping_b = (self.c_t * abs(delta_t) + self.c_h * abs(delta_h)) / self.m_b
        damping_c = (self.c_h * abs(delta_h) + self.c_i * abs(delta_i)) / self.m_c
        rate = max(omega_b + damping_b, omega_c + damping_c)
        return 1.6 / rate

    def check_dt(self, dt):
        """Raise :class:`ParameterError` unless ``dt`` (s) is allowed and stable."""
        reason = PARAMETERS['dt'].check(dt)
        if reason is not None:
            raise ParameterError(reason)
        bound = self.max_stable_dt()
        if dt > bound:
            raise ParameterError(
                f'dt = {dt:g} s exceeds the stability bound {bound:.3g} s of these contact '
                'stiffnesses and masses (1.6 / (omega_max + c delta / m), docs/model.md)')
        if dt > 0.05 * self.period:
            raise ParameterError(
                f'dt = {dt:g} s is more than 1/20 of the excitation period {self.period:g} s')
        return float(dt)

    def to_array(self):
        """Pack the parameters, and the constants derived from them once, for the kernels: a
        float64 array in the order of ``layouts.PARAMETER`` (fields of the same name as given).
        """
        sb = math.sin(self.beta)
        values = dict(
            vars(self), sin_beta=sb, cos_beta=math.cos(self.beta),
            mu_t_slip=self.mu_t if self.thread_slip_coefficient == 'mu_t' else self.mu_ts,
            twist_gain=sb / (1.0 + self.k_i / self.k_h + self.k_i / self.k_t),
            frozen=1.0 if self.deflection_model == 'frozen' else 0.0,
            omega=self.omega, w0=self.w0, accel=self.accel_amplitude,
            inv_k_h=1.0 / self.k_h, inv_k_t=1.0 / self.k_t, inv_sin_beta=1.0 / sb,
            inv_m_b=1.0 / self.m_b, inv_m_c=1.0 / self.m_c, delta_i0=self.preload / self.k_i,
            lower_friction=1.0 if self.lower_flank_friction else 0.0)
        return np.array([values[name] for name in PARAMETER.names], dtype=np.float64)


#: The model parameters' dataclass: its fields and defaults are the table's 'model' rows.
BoltParameters = make_dataclass(
    'BoltParameters', [(n, type(PARAMETERS[n].default), PARAMETERS[n].default)
                       for n in MODEL_PARAMETER_NAMES], bases=(_ModelParameters,),
    frozen=True, namespace={'__module__': __name__, '__doc__': _ModelParameters.__doc__})


def defaults():
    """Return ``{name: default}`` for every row of the table."""
    return {spec.name: spec.default for spec in PARAMETER_TABLE}
