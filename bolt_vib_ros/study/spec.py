"""What a study runs: values, sweeps and Monte Carlo draws of the model's parameters, expanded
into cases (every model parameter plus dt, cycles, method, early stop, dt/2 check). Pure Python;
the option grammar is in docs/study.md, "Options".
"""

import dataclasses
import difflib
import hashlib
import json
import math
import re

import numpy as np

from bolt_vib_ros.core import BoltParameters, PARAMETERS, ParameterError
from bolt_vib_ros.core.parameters import EXCITATION_NAMES, EXCITATIONS, MODEL_PARAMETER_NAMES
from bolt_vib_ros.core.simulate import DEFAULT_DT, excitation_of
from bolt_vib_ros.study.report import TABLE1_PAPER, fmt_value

#: Parameters a case is made of: the model's and the integration step ``dt``.
STUDY_NAMES = MODEL_PARAMETER_NAMES + ('dt',)
#: Every name a study takes: those and the excitation's (docs/excitation.md), which go into a
#: case's ``excitation`` and are columns of the results only in a study that gives them.
ALL_NAMES = STUDY_NAMES + EXCITATION_NAMES
#: Settings whose values are tables 'f:level, ...': ``--sweep`` separates them by ';'.
TABLE_TEXTS = ('psd', 'tones')
#: What a study takes of ``excitation`` ('topic' follows base_accel messages: the node's).
STUDY_EXCITATIONS = tuple(e for e in EXCITATIONS if e != 'topic')


class SpecError(ValueError):
    """A study option that cannot be used; the message names the option and the parameter."""


_TRUE, _FALSE = ('true', 'yes', 'on', '1'), ('false', 'no', 'off', '0')


#: sim_node's own settings (sim/interface.py's NODE_ROWS, which a study may not import; a test
#: holds the two equal): named as such when given to a study.
NODE_SETTINGS = frozenset((
    'real_time_factor', 'publish_rate', 'diagnostics_rate', 'release_period', 'publish_clock',
    'clock_rate', 'frame_id', 'input_type', 'input_axis', 'input_timeout', 'input_highpass',
    'status_period'))


def _spec_of(name, option):
    """The table row of a study parameter; SpecError for a node setting or an unknown name."""
    if name in NODE_SETTINGS:
        raise SpecError(f'{option}: {name} is a setting of the ROS node, not of the model; '
                        f'the study parameters are {", ".join(ALL_NAMES)}')
    if name not in ALL_NAMES:
        close = difflib.get_close_matches(name, ALL_NAMES, n=3)
        hint = f' (did you mean {", ".join(close)}?)' if close else ''
        raise SpecError(f'{option}: unknown parameter {name!r}{hint}; the study parameters '
                        f'are {", ".join(ALL_NAMES)}')
    return PARAMETERS[name]


def parse_value(name, text, option='--set'):
    """``text`` as a value of parameter ``name`` (its type: float, int, bool or str), checked
    against the table; SpecError naming the option, the parameter and its allowed range."""
    spec = _spec_of(name, option)
    kind = type(spec.default)
    text = text.strip()
    if kind is bool:
        if text.lower() not in _TRUE + _FALSE:
            raise SpecError(f'{option}: {name} must be true or false, got {text!r}')
        value = text.lower() in _TRUE
    elif kind is str:
        value = text
        if name == 'excitation' and value == 'topic':
            raise SpecError(f"{option}: excitation is a setting of the ROS node when 'topic' "
                            '(it follows base_accel messages); a study takes '
                            f'{", ".join(STUDY_EXCITATIONS)}')
    else:
        try:
            value = kind(text)
        except ValueError:
            what = ('a whole number' if kind is int
                    else f'a number in {spec.unit or "1 (dimensionless)"}')
            raise SpecError(f'{option}: {name} must be {what}, got {text!r}') from None
    return _checked(spec, value, option)


def _checked(spec, value, option):
    reason = spec.check(value)
    if reason is not None:
        raise SpecError(f'{option}: {reason}')
    return value


def _split_assignment(text, option):
    name, sep, rest = text.partition('=')
    name = name.strip()
    if not sep or not name or not rest.strip():
        raise SpecError(f'{option} expects NAME=VALUE, got {text!r}')
    return name, rest.strip()


def parse_set(items):
    """``['preload=12', 'v_min=1e-5']`` -> ``{'preload': 12.0, 'v_min': 1e-05}``."""
    values = {}
    for item in items or ():
        name, text = _split_assignment(item, '--set')
        if name in values:
            raise SpecError(f'--set: {name} given twice')
        values[name] = parse_value(name, text)
    return values


@dataclasses.dataclass
class Sweep:
    """One swept parameter: its name, its values and whether they are log-spaced."""

    name: str
    values: list
    log: bool = False


def parse_sweep(text):
    """Parse one ``--sweep`` argument (``v1,v2,...``, ``start:stop:num[:log]``)."""
    name, rest = _split_assignment(text, '--sweep')
    spec = _spec_of(name, '--sweep')
    if name in TABLE_TEXTS:         # 'f:A, ...' texts: the values separated by ';'
        return _listed(name, rest.split(';'))
    if ':' in rest:
        if type(spec.default) is not float:
            raise SpecError(f'--sweep: {name} is not a number; list its values with commas')
        parts = rest.split(':')
        log = len(parts) == 4 and parts[3].strip().lower() == 'log'
        if len(parts) != 3 and not log:
            raise SpecError(f'--sweep: {name}={rest!r}: use start:stop:num or '
                            'start:stop:num:log')
        try:
            start, stop, num = float(parts[0]), float(parts[1]), int(parts[2])
        except ValueError:
            raise SpecError(f'--sweep: {name}={rest!r}: start and stop must be numbers and '
                            'num an integer') from None
        if num < 1:
            raise SpecError(f'--sweep: {name}: num must be at least 1, got {num}')
        if log and (start <= 0 or stop <= 0):
            raise SpecError(f'--sweep: {name}: a log sweep needs start and stop > 0')
        values = (np.geomspace if log else np.linspace)(start, stop, num)
        return Sweep(name, [_checked(spec, float(v), '--sweep') for v in values], log)
    return _listed(name, rest.split(','))


def _listed(name, texts):
    values = [parse_value(name, v, '--sweep') for v in texts if v.strip()]
    if not values:
        raise SpecError(f'--sweep: {name} has no values')
    if len(set(values)) != len(values):
        raise SpecError(f'--sweep: {name} lists a value twice')
    return Sweep(name, values)


_DIST = re.compile(r'^\s*(normal|uniform|lognormal)\s*\(\s*([^,()]+)\s*,\s*([^,()]+)\s*\)\s*$')


@dataclasses.dataclass
class Distribution:
    """A Monte Carlo distribution of parameter ``name``: ``kind`` ``'normal'`` (a, b = mean, sd),
    ``'uniform'`` (a, b = lo, hi) or ``'lognormal'`` (``a * exp(b Z)``, Z standard normal)."""

    name: str
    kind: str
    a: float
    b: float

    def draw(self, rng, n):
        """``n`` draws (float64 array) from ``rng`` (a numpy Generator)."""
        if self.kind == 'lognormal':
            return self.a * np.exp(self.b * rng.standard_normal(n))
        return getattr(rng, self.kind)(self.a, self.b, n)   # rng.normal, rng.uniform

    def text(self):
        return f'{self.kind}({self.a:g}, {self.b:g})'


def parse_vary(text):
    """Parse one ``--vary NAME=normal(mean,sd)`` (or uniform / lognormal) argument."""
    name, rest = _split_assignment(text, '--vary')
    spec = _spec_of(name, '--vary')
    if type(spec.default) is not float:
        raise SpecError(f'--vary: {name} is not a number; use --sweep for its values')
    match = _DIST.match(rest)
    if match is None:
        raise SpecError(f'--vary: {name}={rest!r}: use normal(mean,sd), uniform(lo,hi) or '
                        'lognormal(median,s)')
    kind = match.group(1)
    try:
        a, b = float(match.group(2)), float(match.group(3))
    except ValueError:
        raise SpecError(f'--vary: {name}={rest!r}: the two arguments must be numbers') from None
    if not (math.isfinite(a) and math.isfinite(b)):
        raise SpecError(f'--vary: {name}: arguments must be finite')
    if kind == 'normal' and b <= 0:
        raise SpecError(f'--vary: {name}: normal needs sd > 0, got {b:g}')
    if kind == 'uniform' and not a < b:
        raise SpecError(f'--vary: {name}: uniform needs lo < hi, got {a:g}, {b:g}')
    if kind == 'lognormal' and (a <= 0 or b <= 0):
        raise SpecError(f'--vary: {name}: lognormal needs median > 0 and s > 0')
    for v in ((a, b) if kind == 'uniform' else (a,)):
        _checked(spec, v, '--vary')
    return Distribution(name, kind, a, b)


#: The paper's two studies: base values, sweeps, cycles and dt (the levels' dt: docs/study.md,
#: "Presets").
PRESETS = {
    'table1': dict(set={'accel_amplitude': 750.0, 'frequency': 500.0},
                   sweeps=[Sweep('preload', sorted(TABLE1_PAPER))], cycles=40000,
                   dt=DEFAULT_DT),
    'levels': dict(set={'preload': 20.0, 'frequency': 500.0},
                   sweeps=[Sweep('accel_amplitude', [10.0, 80.0, 100.0, 250.0, 500.0, 600.0,
                                                     750.0, 1000.0, 2000.0])],
                   cycles=40000, dt=5.0e-7),
}


def case_id(case):
    """Stable 12-hex-digit id of a case's inputs (same inputs -> same id, for --resume)."""
    keys = ('params', 'dt', 'cycles', 'method', 'early_stop', 'check_dt')
    if case.get('excitation'):      # only if given: a study without it keeps its ids (--resume)
        keys += ('excitation',)
    blob = json.dumps({k: case[k] for k in keys}, sort_keys=True)
    return hashlib.sha1(blob.encode()).hexdigest()[:12]


def build_cases(base, sweeps=(), distributions=(), samples=0, seed=0, cycles=5000,
                method='hybrid', early_stop=True, check_dt=True):
    """Expand the base values (the rest: the table's defaults), the sweeps (cartesian product,
    first outermost) and the same ``samples`` Monte Carlo draws at every grid point into case
    dicts: ``index``, ``id``, ``params`` (every model parameter), ``dt``, ``cycles``, ``method``,
    ``early_stop``, ``check_dt``, ``excitation``, ``swept`` and ``varied`` (``{name: value}``),
    ``sample`` (-1 without Monte Carlo), ``invalid`` (None or why a draw is not usable).
    SpecError if a grid point (no draw involved) is not a valid parameter set."""
    names = [s.name for s in sweeps] + [d.name for d in distributions]
    for name in names:
        if name in base:
            raise SpecError(f'{name} is both fixed (--set or a preset) and swept or varied')
    twice = [n for n in dict.fromkeys(names) if names.count(n) > 1]
    if twice:
        raise SpecError(', '.join(twice) + ': swept twice, or swept and varied')
    if distributions and samples < 1:
        raise SpecError('--vary needs --samples N (N >= 1)')
    if samples and not distributions:
        raise SpecError('--samples needs at least one --vary')
    rng = np.random.default_rng(seed)
    draws = {d.name: [float(v) for v in d.draw(rng, samples)] for d in distributions}
    grid = [{}]
    for sw in sweeps:
        grid = [dict(point, **{sw.name: v}) for point in grid for v in sw.values]
    defaults = {name: PARAMETERS[name].default for name in STUDY_NAMES}
    cases = []
    for point in grid:
        for k in range(samples if distributions else 1):
            varied = {name: draws[name][k] for name in draws}
            values = dict(defaults, **base, **point, **varied)
            dt = float(values.pop('dt'))
            excitation = {n: values.pop(n) for n in EXCITATION_NAMES if n in values}
            case = dict(params=values, dt=dt, cycles=int(cycles), method=method,
                        early_stop=bool(early_stop), check_dt=bool(check_dt),
                        swept=dict(point), varied=varied, sample=k if distributions else -1,
                        invalid=None, excitation=excitation)
            case['invalid'] = validate_case(case)
            if case['invalid'] is not None and not varied:
                where = ', '.join(f'{n} = {fmt_value(v)}' for n, v in point.items())
                raise SpecError(case['invalid'] + (f' (at {where})' if where else ''))
            case.update(id=case_id(case), index=len(cases))
            cases.append(case)
    return cases


def columns(cases):
    """The parameter columns of a study: the model's and dt, then the excitation settings
    that any case gives."""
    given = set().union(*(c.get('excitation', {}) for c in cases))
    return STUDY_NAMES + tuple(n for n in EXCITATION_NAMES if n in given)


def validate_case(case):
    """Return ``None`` if the case can run, else the reason (naming the parameter)."""
    try:
        params = BoltParameters(**case['params'])
        params.check_dt(case['dt'])
        if case['check_dt']:
            params.check_dt(case['dt'] / 2.0)
        excitation_of(params, case.get('excitation'))
    except (ParameterError, TypeError) as exc:
        return str(exc)
    return None
