"""The study with the shaker's generated modes (issue 18): random over seeds and levels, and a
sweep, each a short run in one worker."""

import csv

from bolt_vib_ros.study import cli as study

#: Flat 100-1000 Hz: RMS sqrt(level x 900 Hz).
PSD = '100:50, 1000:50'
COMMON = ['--set', 'accel_amplitude=300', '--set', 'initial_motion=base', '--set',
          'statistics_period=0.002', '--cycles', '60', '--no-check-dt', '--no-early-stop',
          '--no-plot', '--quiet', '--workers', '1']


def _rows(path):
    with open(path, newline='') as fh:
        return list(csv.DictReader(fh))


def _cycles(out, case_id):
    (path,) = (out / 'cycles').glob(f'{case_id}_*.csv')
    with open(path) as fh:
        fh.readline()
        return list(csv.DictReader(fh))


def test_random_over_seeds_and_levels(tmp_path):
    out = tmp_path / 'random'
    code = study.main(COMMON + ['--set', 'excitation=random', '--set', 'random_clip=0',
                                '--sweep', f'psd={PSD}; 100:5, 1000:5',
                                '--sweep', 'random_seed=1,2,3', '--out', str(out)])
    assert code == 0
    rows = _rows(out / 'results.csv')
    assert len(rows) == 6 and all(r['status'] == 'ok' for r in rows), rows
    assert {r['psd'] for r in rows} == {PSD, '100:5, 1000:5'}
    assert [r['random_seed'] for r in rows[:3]] == ['1', '2', '3']
    # 60 windows of the requested 2 ms: the last ends at 0.12 s of simulated time.
    last = _cycles(out, rows[0]['id'])[-1]
    assert float(last['t_end']) == 0.12 and int(last['cycle']) == 59
    force = [float(r['final_clamp_force_N']) for r in rows]
    # Another seed, another noise, another run.
    assert len(set(force[:3])) == 3
    # Ten times the PSD level (sqrt 10 the RMS) shakes the joint further from its pre-load.
    loose = [abs(20.0 - f) for f in force]
    assert min(loose[:3]) > max(loose[3:])


def test_a_near_constant_sweep_is_the_sine(tmp_path):
    # A linear sweep 500 -> 500.01 Hz is a 500 Hz sine of the same amplitude: the generated
    # base through the 5 Hz high-pass integrator must loosen the joint as the analytic sine
    # (initial_motion base: the analytic base starts at velocity A / omega with the bolt; with
    # 'rest' that step at t = 0 is a shock the generated base, starting at rest, does not give).
    sweep, sine = tmp_path / 'sweep', tmp_path / 'sine'
    assert study.main(COMMON + ['--set', 'excitation=sweep', '--set', 'sweep_start=500',
                                '--set', 'sweep_stop=500.01', '--set', 'sweep_law=linear',
                                '--set', 'sweep_rate=0.01', '--out', str(sweep)]) == 0
    assert study.main(COMMON + ['--out', str(sine)]) == 0
    (a,), (b,) = _rows(sweep / 'results.csv'), _rows(sine / 'results.csv')
    assert a['status'] == b['status'] == 'ok'
    assert a['excitation'] == 'sweep' and 'excitation' not in b
    loss_sweep = 20.0 - float(a['final_clamp_force_N'])
    loss_sine = 20.0 - float(b['final_clamp_force_N'])
    assert loss_sine > 0.02
    assert abs(loss_sweep - loss_sine) < 0.05 * loss_sine, (loss_sweep, loss_sine)
