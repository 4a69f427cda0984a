"""Tables, figures and checks of a study's results (typed rows of results.csv); the paper's
numbers here (Table 1, sections 4-5 of Basava & Hess) are only references to compare with."""

import math
import os

import numpy as np

from bolt_vib_ros.study.files import atomic_write, read_series

#: Table 1 of the paper (750 m/s^2, 500 Hz): pre-load N -> (steady clamp force N,
#: +- N, change %, cycles to steady).
TABLE1_PAPER = {
    12.0: (21.014, 0.068, 75.1, 15050),
    15.0: (22.525, 0.075, 50.3, 12500),
    17.0: (23.490, 0.030, 38.2, 1700),
    20.0: (25.009, 0.007, 25.1, 2000),
    25.0: (27.479, 0.031, 11.0, 2050),
    30.0: (29.975, 0.025, 0.0, 0),
    35.0: (34.760, 0.520, -0.7, 150),
    40.0: (39.640, 0.000, -1.0, 200),
    45.0: (42.135, 0.005, -6.4, 1850),
    55.0: (47.135, 0.005, -14.4, 6800),
    75.0: (57.135, 0.005, -23.9, 15500),
    100.0: (69.633, 0.004, -30.4, 26650),
}
#: The Table 1 check: tolerance N (sign of the change right), the rows this transcription is
#: known to miss (docs/notes.md), the rows that must be within the tolerance.
TABLE1_TOL = 0.2
TABLE1_KNOWN_MISSES = (12.0, 15.0)
TABLE1_MIN_HITS = 10


def fmt_value(v):
    """A parameter value as text: numbers ``%g``."""
    return f'{v:g}' if isinstance(v, float) else str(v)


def _diff(row):
    """dt/2 - dt of a row as text ('' without the dt/2 run)."""
    return '' if math.isnan(row['half_dt_diff_N']) else f"{row['half_dt_diff_N']:+.3f}"


def results_table(rows, names):
    """Markdown table of the rows, with the swept/varied parameter columns ``names``."""
    head = ['case', *names, 'status', 'F_ss (N)', '+- (N)', 'change %', 'cycles to steady',
            'cycles run', 'F_end (N)', 'dt/2 - dt (N)', 'converged']
    lines = ['| ' + ' | '.join(head) + ' |', '|' + '---:|' * (len(head) - 1) + ':---:|']
    for r in rows:
        cells = [str(r['case'])] + [fmt_value(r[n]) for n in names] + [r['status']]
        if r['status'] == 'ok':
            cells += [f"{r['steady_clamp_force_N']:.3f}", f"{r['plusminus_N']:.3f}",
                      f"{r['change_pct']:+.1f}", str(r['cycles_to_steady']), str(r['cycles']),
                      f"{r['final_clamp_force_N']:.3f}", _diff(r),
                      'yes' if r['converged'] else 'no']
        else:
            cells += ['', '', '', '', str(r['cycles']), '', '', 'no']
        lines.append('| ' + ' | '.join(cells) + ' |')
    return '\n'.join(lines)


def _table1_rows(rows):
    """Rows that are Table 1 cases: a listed pre-load, every other model parameter at the
    paper's value (750 m/s^2, 500 Hz, section 3), any dt, no Monte Carlo draw."""
    from bolt_vib_ros.core import PARAMETERS
    paper = {s.name: s.default for s in PARAMETERS.values()
             if s.group == 'model' and s.name != 'preload'}
    return [r for r in rows if r.get('preload') in TABLE1_PAPER and r['sample'] < 0
            and all(r.get(n) == v for n, v in paper.items())]


def comparison(rows, out):
    """Markdown table of the paper's Table 1 against this study's rows, also written to
    comparison.md; None without a Table 1 row."""
    t1 = _table1_rows(rows)
    if not t1:
        return None
    lines = ['| P (N) | paper F_ss (N) | this F_ss (N) | diff (N) | paper % | this % | '
             'paper cycles | this cycles | dt/2 - dt (N) | converged | within 0.2 N |',
             '|---:|---:|---:|---:|---:|---:|---:|---:|---:|:---:|:---:|']
    for r in t1:
        paper = TABLE1_PAPER[r['preload']]
        head = f"| {r['preload']:g} | {paper[0]:.3f} +- {paper[1]:.3f} | "
        if r['status'] != 'ok':
            lines.append(head + f"{r['status']} | | {paper[2]:+.1f} | | {paper[3]} | | | no "
                         '| no |')
            continue
        ok = table1_hit(r)
        known = ' (known miss)' if not ok and r['preload'] in TABLE1_KNOWN_MISSES else ''
        lines.append(
            head + f"{r['steady_clamp_force_N']:.3f} +- {r['plusminus_N']:.3f} | "
            f"{r['steady_clamp_force_N'] - paper[0]:+.3f} | {paper[2]:+.1f} | "
            f"{r['change_pct']:+.1f} | {paper[3]} | {r['cycles_to_steady']} | {_diff(r)} | "
            f"{'yes' if r['converged'] else 'no'} | {'yes' if ok else 'no'}{known} |")
    lines += ['', f'{sum(map(table1_hit, t1))} of {len(t1)} rows within {TABLE1_TOL:g} N of '
              'the paper with the sign of change right.']
    text = '\n'.join(lines)
    atomic_write(os.path.join(out, 'comparison.md'), text + '\n')
    return text


def table1_hit(row):
    """Whether a 750 m/s^2 row is within :data:`TABLE1_TOL` of Table 1 with the sign right."""
    paper = TABLE1_PAPER[row['preload']]
    return bool(row['status'] == 'ok'
                and abs(row['steady_clamp_force_N'] - paper[0]) <= TABLE1_TOL
                and np.sign(row['change_pct']) * np.sign(paper[2]) >= 0)


def check_table1(rows):
    """The CI check of the Table 1 preset, (passed, lines): all 12 rows ran, at least
    :data:`TABLE1_MIN_HITS` are hits (:func:`table1_hit`), every miss a known one."""
    t1 = {r['preload']: r for r in _table1_rows(rows)}
    missing = sorted(set(TABLE1_PAPER) - set(t1))
    lines = ['missing rows: ' + ', '.join(f'{p:g} N' for p in missing)] if missing else []
    hits = [p for p, r in sorted(t1.items()) if table1_hit(r)]
    misses = [p for p in sorted(t1) if p not in hits]
    unexpected = [p for p in misses if p not in TABLE1_KNOWN_MISSES]
    lines.append(f'{len(hits)} of {len(TABLE1_PAPER)} rows within {TABLE1_TOL:g} N of Table 1 '
                 f'with the sign of change right (need {TABLE1_MIN_HITS})')
    for p in misses:
        r = t1[p]
        kind = 'known miss' if p in TABLE1_KNOWN_MISSES else 'UNEXPECTED miss'
        got = f"{r['steady_clamp_force_N']:.3f} N" if r['status'] == 'ok' else r['status']
        lines.append(f'{p:g} N: {kind}: {got} against the paper\'s {TABLE1_PAPER[p][0]:.3f} N')
    return not missing and len(hits) >= TABLE1_MIN_HITS and not unexpected, lines


def check_levels(rows):
    """The CI check of the levels preset, (passed, lines): every level ran and, by level, the
    change goes from loosening to tightening once (the paper's section 5)."""
    levels = sorted((r for r in rows if r['sample'] < 0), key=lambda r: r['accel_amplitude'])
    bad = [r for r in levels if r['status'] != 'ok']
    good = [r for r in levels if r['status'] == 'ok']
    lines = [f"{r['accel_amplitude']:g} m/s^2: {r['status']}: {r['error']}" for r in bad]
    signs = [np.sign(r['change_pct']) for r in good]
    text = ' '.join(f"{r['accel_amplitude']:g}:{'-' if r['change_pct'] < 0 else '+'}"
                    for r in good)
    first_up = next((i for i, s in enumerate(signs) if s > 0), 0)    # 0: never loosens
    pattern = first_up > 0 and all(s > 0 for s in signs[first_up:])
    lines += [f'signs of the change by level (m/s^2): {text}',
              'first loosening, then tightening as the level increases: '
              + ('yes' if pattern else 'NO'),
              f"{sum(r['converged'] for r in levels)} of {len(levels)} levels converged "
              '(dt against dt/2 within the tolerance)']
    return (not bad and pattern), lines


# --- Monte Carlo ----------------------------------------------------------------------------

PERCENTILES = (5, 25, 50, 75, 95)


def montecarlo_summary(rows, varied):
    """The steady clamp force over one grid point's rows (counts, percentiles, mean, sd, min,
    max) and its Spearman rank correlation with each varied input ({name: (rho, p)})."""
    from scipy.stats import spearmanr
    good = [r for r in rows if r['status'] == 'ok' and math.isfinite(r['steady_clamp_force_N'])]
    f = np.array([r['steady_clamp_force_N'] for r in good])
    out = dict(n=len(rows), n_ok=len(good), n_converged=sum(r['converged'] for r in good))
    if f.size == 0:
        return out
    out.update(percentiles={p: float(np.percentile(f, p)) for p in PERCENTILES},
               mean=float(f.mean()), sd=float(f.std(ddof=1)) if f.size > 1 else 0.0,
               min=float(f.min()), max=float(f.max()), spearman={})
    for name in varied:
        x = np.array([r[name] for r in good])
        rho, pval = (spearmanr(x, f) if f.size > 2 and np.ptp(x) > 0 and np.ptp(f) > 0
                     else (float('nan'), float('nan')))
        out['spearman'][name] = (float(rho), float(pval))
    return out


def montecarlo_text(summary, title):
    """Markdown text of :func:`montecarlo_summary`."""
    lines = [f'### {title}', '',
             f"{summary['n']} samples, {summary['n_ok']} ran to a steady state, "
             f"{summary['n_converged']} converged (dt against dt/2)."]
    if 'percentiles' not in summary:
        return '\n'.join(lines)
    lines += ['', '| steady clamp force | N |', '|---|---:|']
    lines += [f'| {p}th percentile | {v:.3f} |' for p, v in summary['percentiles'].items()]
    lines += [f"| mean | {summary['mean']:.3f} |", f"| standard deviation | {summary['sd']:.3f} |",
              f"| min / max | {summary['min']:.3f} / {summary['max']:.3f} |", '',
              '| input | Spearman rank correlation with F_ss | p-value |', '|---|---:|---:|']
    order = sorted(summary['spearman'].items(),
                   key=lambda kv: -abs(kv[1][0]) if math.isfinite(kv[1][0]) else 0)
    lines += [f'| {name} | {rho:+.3f} | {p:.2g} |' for name, (rho, p) in order]
    return '\n'.join(lines)


# --- figures --------------------------------------------------------------------------------

def _plt():
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def _colours(n):
    if n <= 10:
        return [_plt().get_cmap('tab10')(i) for i in range(n)]
    cmap = _plt().get_cmap('turbo')
    return [cmap(0.05 + 0.9 * i / max(n - 1, 1)) for i in range(n)]


def _label(values, units):
    """``name = value unit, ...`` of ``values`` (a dict)."""
    return ', '.join(f'{n} = {fmt_value(v)} {units.get(n, "")}'.rstrip()
                     for n, v in values.items())


def _save(fig, path):
    """Grid every panel, write the figure, close it."""
    for ax in fig.axes:
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    _plt().close(fig)


def _groups(rows, names):
    """The rows by their values of ``names``: ``[(values, rows)]``, in the values' text order."""
    groups = {}
    for r in rows:
        groups.setdefault(tuple(r[n] for n in names), []).append(r)
    return sorted(groups.items(), key=lambda kv: str(kv[0]))


def plot_cycles(rows, series, names, units, out):
    """clamp_force.png: per-cycle mean clamp force against simulated time, one colour per case
    (``series``: ``{case id: (t_end s, mean N)}``); over 6 cases of both signs: a panel each."""
    runs = [r for r in rows if r['id'] in series]
    if not runs:
        return
    loos = [r for r in runs if r['status'] == 'ok' and r['change_pct'] < 0]
    tight = [r for r in runs if r not in loos]
    panels = ([(tight, 'tightening or steady'), (loos, 'loosening')]
              if len(runs) > 6 and loos and tight else [(runs, '')])
    colour_of = dict(zip((r['id'] for r in runs), _colours(len(runs))))
    fig, axes = _plt().subplots(len(panels), 1, figsize=(8, 3.6 * len(panels)), squeeze=False)
    for ax, (group, what) in zip(axes[:, 0], panels):
        for r in group:
            t, f = series[r['id']]
            ax.plot(t, f, color=colour_of[r['id']], linewidth=1.2,
                    label=_label({n: r[n] for n in names}, units) or f"case {r['case']}")
        ax.set_title('Clamp force' + (f': {what}' if what else ''), fontsize=10)
        ax.set(xlabel='simulated time t (s)', ylabel='clamp force F_c, cycle mean (N)')
        if len(group) <= 12:
            ax.legend(fontsize=7, ncol=2 if len(group) > 6 else 1, loc='best')
    _save(fig, os.path.join(out, 'clamp_force.png'))


def plot_vs_parameter(rows, sweep, other, units, out):
    """steady_vs_<name>.png: the steady clamp force against one swept parameter, a line per
    value of ``other``."""
    name, unit = sweep.name, units[sweep.name]
    fig, ax = _plt().subplots(figsize=(7, 4))
    groups = _groups([r for r in rows if r['status'] == 'ok'], other)
    for colour, (key, group) in zip(_colours(max(len(groups), 1)), groups):
        group.sort(key=lambda r: r[name])
        x, f, pm, half = (np.array([r[k] for r in group], dtype=float) for k in (
            name, 'steady_clamp_force_N', 'plusminus_N', 'half_dt_clamp_force_N'))
        conv = np.array([r['converged'] for r in group])
        ax.errorbar(x, f, yerr=pm, color=colour, linewidth=1.2, capsize=2,
                    label=_label(dict(zip(other, key)), units) or None)
        ax.plot(x[conv], f[conv], 'o', color=colour)
        ax.plot(x[~conv], f[~conv], 'o', mfc='white', color=colour)
        if np.isfinite(half).any():
            ax.plot(x, half, 'x', color=colour, markersize=5)
    if sweep.log:
        ax.set_xscale('log')
    ax.set(xlabel=f'{name} ({unit})' if unit else name, ylabel='steady clamp force F_ss (N)')
    ax.set_title(f'Steady clamp force against {name}\n'
                 '(filled: converged, open: not, x: dt/2 run)', fontsize=9)
    if 1 < len(groups) <= 12:
        ax.legend(fontsize=7)
    _save(fig, os.path.join(out, f'steady_vs_{name}.png'))


def plot_histogram(rows, path, title):
    """Histogram of the steady clamp force over the Monte Carlo samples."""
    f = np.array([r['steady_clamp_force_N'] for r in rows if r['status'] == 'ok'])
    fig, ax = _plt().subplots(figsize=(7, 3.8))
    if f.size:
        bins = max(5, min(40, int(np.sqrt(f.size)) * 2))
        ax.hist(f, bins=bins, color='tab:blue', edgecolor='white')
        for p, style in ((5, ':'), (50, '-'), (95, ':')):
            ax.axvline(np.percentile(f, p), color='tab:red', linestyle=style,
                       label=f'{p}th percentile')
        ax.legend(fontsize=8)
    ax.set(xlabel='steady clamp force F_ss (N)', ylabel='samples')
    ax.set_title(title, fontsize=10)
    _save(fig, path)


def figures(rows, out, sweeps, varied, units):
    """clamp_force.png (up to 24 cases) and steady_vs_<name>.png for each swept number."""
    swept = [s.name for s in sweeps]
    shown = [r for r in rows if r['status'] in ('ok', 'diverged')]
    if len(shown) <= 24:
        series = {r['id']: s for r in shown
                  if (s := read_series(out, r)) is not None and s[0].size}
        plot_cycles(shown, series, swept + varied, units, out)
    for sw in sweeps:
        if len(sw.values) > 1 and isinstance(sw.values[0], float) and (
                len(sweeps) <= 2 or all(len(s.values) == 1 for s in sweeps if s is not sw)):
            plot_vs_parameter(rows, sw, [s for s in swept if s != sw.name], units, out)


def montecarlo(rows, out, swept, dists, no_plot):
    """montecarlo.md (and histogram*.png) per grid point; returns the text."""
    varied = [d.name for d in dists]
    inputs = ', '.join(f'{d.name} {d.text()}' for d in dists)
    texts = []
    for key, group in _groups(rows, swept):
        where = ', '.join(f'{s} = {fmt_value(v)}' for s, v in zip(swept, key))
        at = f' at {where}' if where else ''
        texts.append(montecarlo_text(montecarlo_summary(group, varied), 'Monte Carlo' + at))
        if not no_plot:
            suffix = ''.join(f'_{s}{fmt_value(v)}' for s, v in zip(swept, key))
            plot_histogram(group, os.path.join(out, f'histogram{suffix}.png'),
                           f'Steady clamp force, {len(group)} samples{at}\n{inputs}')
    text = '\n\n'.join(texts)
    atomic_write(os.path.join(out, 'montecarlo.md'), text + '\n')
    return text


def check(preset, rows):
    """Print the preset's check against the paper; the exit status (0 passed, 1 not)."""
    if preset not in ('table1', 'levels'):
        print('check: --check needs --preset table1 or levels')
        return 1
    passed, lines = (check_table1 if preset == 'table1' else check_levels)(rows)
    print(f'\ncheck ({preset}):', *('  ' + line for line in lines), sep='\n')
    print('check: ' + ('PASSED' if passed else 'FAILED'))
    return 0 if passed else 1
