"""Study options, case expansion, Monte Carlo statistics, checks and progress output.

No integration here: hand-made rows and hand-computed expectations.
"""

import io
import math

import numpy as np
import pytest

from bolt_vib_ros.study import report
from bolt_vib_ros.study.execute import Progress
from bolt_vib_ros.study.spec import (
    SpecError, build_cases, parse_set, parse_sweep, parse_vary)


def test_sweep_forms():
    assert parse_sweep('preload=10:20:3').values == [10.0, 15.0, 20.0]
    sw = parse_sweep('v_min=1e-5:1e-3:3:log')
    assert sw.log and sw.values == pytest.approx([1e-5, 1e-4, 1e-3], rel=1e-12)
    assert parse_sweep('preload=12,15.5').values == [12.0, 15.5]
    assert parse_sweep('lower_flank_friction=true,false').values == [True, False]
    assert parse_sweep('thread_slip_coefficient=mu_t,mu_ts').values == ['mu_t', 'mu_ts']
    with pytest.raises(SpecError, match='initial_motion is not a number'):
        parse_sweep('initial_motion=0:1:2')
    with pytest.raises(SpecError, match='lists a value twice'):
        parse_sweep('preload=20,20')


def test_set_records_types():
    assert parse_set(['preload=12', 'v_min=1e-5', 'lower_flank_friction=no']) == {
        'preload': 12.0, 'v_min': 1e-5, 'lower_flank_friction': False}
    with pytest.raises(SpecError, match='given twice'):
        parse_set(['preload=12', 'preload=13'])


def test_cartesian_product_order_and_values():
    cases = build_cases({'dt': 1e-6, 'accel_amplitude': 500.0},
                        [parse_sweep('preload=20,40'), parse_sweep('mu_t=0.1:0.3:3')],
                        cycles=100)
    points = [(c['params']['preload'], c['params']['mu_t']) for c in cases]
    assert points == [(20.0, 0.1), (20.0, 0.2), (20.0, 0.3),
                      (40.0, 0.1), (40.0, 0.2), (40.0, 0.3)]
    assert all(c['params']['accel_amplitude'] == 500.0 for c in cases)
    # Every other parameter keeps the paper's value (section 3).
    assert all(c['params']['k_h'] == 2.025e7 and c['params']['m_b'] == 0.0096 for c in cases)
    assert len({c['id'] for c in cases}) == 6
    again = build_cases({'dt': 1e-6, 'accel_amplitude': 500.0},
                        [parse_sweep('preload=20,40'), parse_sweep('mu_t=0.1:0.3:3')],
                        cycles=100)
    assert [c['id'] for c in again] == [c['id'] for c in cases]
    other = build_cases({'dt': 1e-6, 'accel_amplitude': 500.0},
                        [parse_sweep('preload=20,40'), parse_sweep('mu_t=0.1:0.3:3')],
                        cycles=200)
    assert not {c['id'] for c in other} & {c['id'] for c in cases}


def test_invalid_grid_point_is_a_usage_error():
    # dt = 1e-6 is stable, but k_t = 1e11 N/m makes it unstable: named at once.
    with pytest.raises(SpecError, match=r'stability bound.*k_t = 1e\+11'):
        build_cases({'dt': 1e-6}, [parse_sweep('k_t=2.8e7,1e11')])


def test_monte_carlo_draws():
    dists = [parse_vary('mu_t=normal(0.2,0.02)'), parse_vary('k_t=uniform(2e7,3e7)'),
             parse_vary('v_min=lognormal(1e-4,0.5)')]
    cases = build_cases({'dt': 1e-6}, [], dists, samples=4000, seed=7, cycles=100)
    mu = np.array([c['params']['mu_t'] for c in cases])
    kt = np.array([c['params']['k_t'] for c in cases])
    vm = np.array([c['params']['v_min'] for c in cases])
    # Sample statistics of 4000 draws: standard error of the mean 0.02/sqrt(4000) = 3.2e-4.
    assert abs(mu.mean() - 0.2) < 1.5e-3 and abs(mu.std() - 0.02) < 1.5e-3
    assert kt.min() >= 2e7 and kt.max() <= 3e7 and abs(kt.mean() - 2.5e7) < 1e5
    assert abs(np.median(vm) / 1e-4 - 1) < 0.05
    assert abs(np.log(vm).std() - 0.5) < 0.03
    assert [c['sample'] for c in cases[:3]] == [0, 1, 2]
    same = build_cases({'dt': 1e-6}, [], dists, samples=4000, seed=7, cycles=100)
    assert [c['params']['mu_t'] for c in same] == list(mu)
    other = build_cases({'dt': 1e-6}, [], dists, samples=4000, seed=8, cycles=100)
    assert [c['params']['mu_t'] for c in other] != list(mu)


def test_monte_carlo_same_draws_at_every_grid_point():
    cases = build_cases({'dt': 1e-6}, [parse_sweep('preload=20,40')],
                        [parse_vary('mu_t=normal(0.2,0.02)')], samples=5, seed=3)
    first = [c['params']['mu_t'] for c in cases if c['params']['preload'] == 20.0]
    second = [c['params']['mu_t'] for c in cases if c['params']['preload'] == 40.0]
    assert first == second and len(first) == 5


def test_draw_outside_the_range_is_recorded_not_fatal():
    # normal(0.01, 0.05) gives negative friction coefficients for about 42 % of the draws.
    cases = build_cases({'dt': 1e-6}, [], [parse_vary('mu_t=normal(0.01,0.05)')], samples=50,
                        seed=1)
    bad = [c for c in cases if c['invalid']]
    assert 5 < len(bad) < 45
    assert all('mu_t' in c['invalid'] and c['params']['mu_t'] < 0 for c in bad)


def _row(case, f, status='ok', **params):
    return dict(case=case, id=str(case), status=status, error='', sample=case,
                steady_clamp_force_N=f, plusminus_N=0.0, change_pct=(f - 20) / 20 * 100,
                converged=True, half_dt_diff_N=0.0, **params)


def test_monte_carlo_summary_percentiles_and_rank_correlation():
    rng = np.random.default_rng(0)
    rows = []
    for i in range(101):
        x = float(i)
        noise = float(rng.uniform(0, 1))
        # F is an increasing function of x and does not depend on noise.
        rows.append(_row(i, 20.0 + 0.1 * x + 0.001 * x ** 2, x=x, noise=noise, drop=-x))
    rows.append(_row(101, float('nan'), status='error', x=0.0, noise=0.0, drop=0.0))
    s = report.montecarlo_summary(rows, ['x', 'noise', 'drop'])
    assert s['n'] == 102 and s['n_ok'] == 101
    # The 5th percentile of 101 sorted values is the 6th (index 5): x = 5.
    assert s['percentiles'][5] == pytest.approx(20.0 + 0.5 + 0.025)
    assert s['percentiles'][50] == pytest.approx(20.0 + 5.0 + 2.5)
    assert s['spearman']['x'][0] == pytest.approx(1.0)
    assert s['spearman']['drop'][0] == pytest.approx(-1.0)
    assert abs(s['spearman']['noise'][0]) < 0.3
    text = report.montecarlo_text(s, 'MC')
    # Sorted by the size of the correlation: x and drop before noise.
    assert text.index('| noise |') > text.index('| drop |')


def _table1(overrides, **params):
    from bolt_vib_ros.core import PARAMETERS
    paper = {s.name: s.default for s in PARAMETERS.values() if s.group == 'model'}
    paper.update(params)
    rows = []
    for i, (p, (f, pm, pct, cyc)) in enumerate(sorted(report.TABLE1_PAPER.items())):
        f = overrides.get(p, f)
        rows.append(dict(paper, case=i, id=str(i), status='ok', error='', sample=-1, preload=p,
                         steady_clamp_force_N=f,
                         plusminus_N=pm, change_pct=100 * (f - p) / p, cycles_to_steady=cyc,
                         half_dt_diff_N=0.0, converged=True))
    return rows


def test_table1_check():
    # This project's known result: 12 and 15 N stop low (14.04 and 15.54 N).
    passed, lines = report.check_table1(_table1({12.0: 14.04, 15.0: 15.54}))
    assert passed and '10 of 12 rows' in lines[0]
    assert any('12 N: known miss' in line for line in lines)
    # A 0.3 N miss at 40 N fails, even with 11 hits.
    passed, lines = report.check_table1(_table1({12.0: 14.04, 40.0: 39.34}))
    assert not passed and any('40 N: UNEXPECTED miss' in line for line in lines)
    # Right value, wrong sign of the change (a 30 N row that loosens by 0.1 N passes the
    # 0.2 N band but Table 1 has 0.0 %, sign 0: allowed); 35 N tightening is a miss.
    passed, _ = report.check_table1(_table1({12.0: 14.04, 15.0: 15.54, 35.0: 35.05}))
    assert not passed
    # Rows with another parameter changed are not Table 1 rows.
    passed, lines = report.check_table1(_table1({}, lower_flank_friction=False))
    assert not passed and lines[0].startswith('missing rows: 12 N, 15 N')
    passed, lines = report.check_table1(_table1({}, accel_amplitude=500.0))
    assert not passed
    rows = _table1({})
    del rows[3]
    passed, lines = report.check_table1(rows)
    assert not passed and 'missing rows: 20 N' in lines[0]


def _levels(signs):
    return [dict(case=i, id=str(i), status='ok', error='', sample=-1, accel_amplitude=a,
                 change_pct=s, converged=True)
            for i, (a, s) in enumerate(zip((10.0, 80.0, 250.0, 500.0, 2000.0), signs))]


def test_levels_check_follows_the_papers_text():
    assert report.check_levels(_levels((-50, -50, -15, 4, 13)))[0]
    assert not report.check_levels(_levels((-50, -50, 15, -4, 13)))[0]   # down again
    assert not report.check_levels(_levels((5, 5, 15, 4, 13)))[0]        # never loosens
    assert not report.check_levels(_levels((-5, -5, -15, -4, -13)))[0]   # never tightens
    rows = _levels((-50, -50, -15, 4, 13))
    rows[2]['status'] = 'diverged'
    assert not report.check_levels(rows)[0]


class _Tty(io.StringIO):
    def isatty(self):
        return True


def test_progress_plain_lines_in_a_log_and_bars_on_a_terminal():
    log = io.StringIO()
    p = Progress(4, 4000, 'auto', interval=0.0, stream=log)
    assert p.mode == 'lines'
    for k in range(1, 41):
        p.set(k // 10, k * 100)
    p.close()
    text = log.getvalue()
    assert '\r' not in text
    lines = text.splitlines()
    assert len(lines) == 41
    assert lines[-1].startswith('study: 4/4 cases, 4000/4000 cycles (100 %)')
    tty = _Tty()
    p = Progress(4, 4000, 'auto', stream=tty)
    assert p.mode == 'bar'
    p.set(1, 1000)
    p.close()
    assert 'cases' in tty.getvalue() and 'cycles' in tty.getvalue()


def test_colours_distinct_for_twelve_curves():
    colours = report._colours(12)
    rgb = np.array([c[:3] for c in colours])
    dist = np.sqrt(((rgb[:, None, :] - rgb[None, :, :]) ** 2).sum(-1))
    assert dist[~np.eye(12, dtype=bool)].min() > 0.05
    # Not grey: every colour has a spread between its channels.
    assert all(np.ptp(c) > 0.1 for c in rgb)
    assert math.isclose(len(report._colours(9)), 9)


def test_docs_column_table_matches_the_csv():
    """docs/study.md lists the results.csv columns in the order the study writes them."""
    import os
    import re
    from bolt_vib_ros.study.files import CYCLE_COLUMNS, RESULT_COLUMNS
    from bolt_vib_ros.core import CYCLE
    here = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    with open(os.path.join(here, 'docs', 'study.md')) as fh:
        text = fh.read()
    section = text[text.index('## What it writes'):text.index('## Nothing lost')]
    documented = re.findall(r'^\| `(\w+)` \|', section, flags=re.M)
    assert tuple(documented) == RESULT_COLUMNS
    listed = re.search(r'then the columns `(.*?)`', section, flags=re.S).group(1)
    assert tuple(c.strip() for c in listed.split(',')) == CYCLE_COLUMNS
    assert set(CYCLE_COLUMNS) <= set(CYCLE.names)


def test_final_window_means_use_the_detectors_window():
    from bolt_vib_ros.study.files import CYCLE_COLUMNS, final_window_means
    col = CYCLE_COLUMNS.index('contact_head')
    s = np.zeros((1500, len(CYCLE_COLUMNS)))
    s[-500:, col] = 1.0          # window max(500, 1500 // 10) = 500 cycles
    s[-499:, CYCLE_COLUMNS.index('slip_thread')] = 1.0
    m = final_window_means(s)
    assert m['contact_head'] == 1.0 and m['slip_thread'] == pytest.approx(499 / 500)
    s = np.zeros((6000, len(CYCLE_COLUMNS)))
    s[-600:, col] = 0.5          # window 6000 // 10 = 600 cycles
    s[-601, col] = 1.0
    assert final_window_means(s)['contact_head'] == 0.5
    assert math.isnan(final_window_means(np.zeros((0, len(CYCLE_COLUMNS))))['contact_head'])


def test_node_settings_named_as_such():
    # The study's list of node settings is sim_node's own rows (a study does not import sim).
    from bolt_vib_ros.sim.interface import NODE_ROWS
    from bolt_vib_ros.study.spec import NODE_SETTINGS, SpecError, parse_value
    assert NODE_SETTINGS == {s.name for s in NODE_ROWS}
    for name, text in (('real_time_factor', '0'), ('input_highpass', '1'),
                       ('excitation', 'topic')):
        with pytest.raises(SpecError, match=f'{name} is a setting of the ROS node'):
            parse_value(name, text)
    assert parse_value('excitation', 'random') == 'random'
    assert parse_value('random_seed', '3') == 3 and type(parse_value('random_seed', '3')) is int


def test_excitation_cases():
    # The excitation rows go into a case's 'excitation'; a sine case keeps its former id.
    from bolt_vib_ros.study.spec import Sweep, build_cases, case_id, columns, STUDY_NAMES
    sine = build_cases({'preload': 20.0})[0]
    assert sine['excitation'] == {}
    keys = ('params', 'dt', 'cycles', 'method', 'early_stop', 'check_dt')
    import hashlib
    import json
    blob = json.dumps({k: sine[k] for k in keys}, sort_keys=True)
    assert case_id(sine) == hashlib.sha1(blob.encode()).hexdigest()[:12]
    cases = build_cases({'excitation': 'random', 'psd': '100:50, 1000:50'},
                        [Sweep('random_seed', [1, 2, 3])])
    assert [c['excitation']['random_seed'] for c in cases] == [1, 2, 3]
    assert 'psd' not in cases[0]['params'] and len({c['id'] for c in cases}) == 3
    assert columns(cases) == STUDY_NAMES + ('excitation', 'psd', 'random_seed')
    with pytest.raises(SpecError, match='psd'):
        build_cases({'excitation': 'random', 'psd': '100:50, 90:50'})
