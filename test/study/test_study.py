"""The study command end to end (no rclpy): a Table 1 row against the paper, bad input.

Expected values come from the paper (Table 1 of Basava & Hess) and from hand
calculations, never from an earlier run of this code.
"""

import csv
import json

import pytest

from bolt_vib_ros.study import cli as study
from bolt_vib_ros.core import PARAMETERS
from bolt_vib_ros.study.spec import STUDY_NAMES


def _rows(path):
    with open(path, newline='') as fh:
        return list(csv.DictReader(fh))


def test_20N_row_tightens_to_the_paper_value(tmp_path, capsys):
    """Table 1, 20 N at 750 m/s^2: 25.009 N (+25.1 %), a 5 N effect; tolerance 0.2 N."""
    out = tmp_path / 'out'
    code = study.main(['--preloads', '20', '--workers', '1', '--out', str(out), '--quiet'])
    assert code == 0
    rows = _rows(out / 'results.csv')
    assert len(rows) == 1
    row = rows[0]
    paper_force, _, paper_pct, _ = study.TABLE1_PAPER[20.0]
    assert row['status'] == 'ok', row['error']
    assert abs(float(row['steady_clamp_force_N']) - paper_force) <= 0.2, row
    assert abs(float(row['change_pct']) - paper_pct) <= 1.0
    # dt/2 is in the CSV, not only in the log, and agrees.
    assert abs(float(row['half_dt_clamp_force_N']) - paper_force) <= 0.2
    assert row['converged'] == 'true'
    # Every parameter value the case used is recorded, with the paper's section 3 values.
    for name in STUDY_NAMES:
        assert name in row
    assert float(row['preload']) == 20.0 and float(row['accel_amplitude']) == 750.0
    assert float(row['k_t']) == 2.80e7 and float(row['mu_ts']) == 0.22
    assert float(row['dt']) == 1e-6
    assert row['lower_flank_friction'] == 'true'
    for name in ('contact_thread_final', 'contact_head_final', 'slip_thread_final',
                 'slip_head_final'):
        assert 0.0 <= float(row[name]) <= 1.0
    text = (out / 'comparison.md').read_text()
    assert '| 20 | 25.009' in text
    assert (out / 'clamp_force.png').stat().st_size > 5000
    printed = capsys.readouterr().out
    assert 'simulated s per wall s' in printed and 'dashboard http://127.0.0.1:' in printed
    meta = json.loads((out / 'study.json').read_text())
    assert set(meta['base']) == set(STUDY_NAMES) - {'preload'}
    assert meta['base']['mu_t'] == 0.2 and meta['units']['k_t'] == 'N/m'
    assert meta['sweeps'] == {'preload': [20.0]}
    assert meta['workers'][0]['first_run_s'] > 0


@pytest.mark.parametrize('argv, message', [
    (['--preloads', '20,abc'], 'preload must be a number'),
    (['--preloads', '-5'], 'preload = -5 is outside the allowed range'),
    (['--dt', '1e-3'], 'dt = 0.001 is outside the allowed range [1e-09, 0.0001] s'),
    (['--dt', '5e-5'], 'exceeds the stability bound'),
    (['--set', 'k_t=-1'], 'k_t = -1 is outside the allowed range (0, 1e+11] N/m'),
    (['--set', 'kt=1e7'], "unknown parameter 'kt' (did you mean k_t"),
    (['--set', 'excitation=topic'], 'excitation is a setting of the ROS node'),
    (['--set', 'lower_flank_friction=maybe'], 'lower_flank_friction must be true or false'),
    (['--set', 'initial_motion=moving'], "initial_motion must be one of 'rest', 'base'"),
    (['--set', 'preload'], '--set expects NAME=VALUE'),
    (['--sweep', 'preload=10:20'], 'use start:stop:num'),
    (['--sweep', 'v_min=0:1e-3:3:log'], 'log sweep needs start and stop > 0'),
    (['--sweep', 'v_min=1e-5,1'], 'v_min = 1 is outside the allowed range'),
    (['--sweep', 'preload=20,30', '--preloads', '40'], 'swept twice'),
    (['--set', 'preload=20', '--preloads', '40'], 'both fixed'),
    (['--vary', 'mu_t=normal(0.2,0.02)'], '--vary needs --samples'),
    (['--vary', 'mu_t=normal(0.2,-1)', '--samples', '3'], 'normal needs sd > 0'),
    (['--vary', 'mu_t=gauss(0.2,0.1)', '--samples', '3'], 'use normal(mean,sd)'),
    (['--vary', 'initial_motion=uniform(0,1)', '--samples', '3'], 'is not a number'),
    (['--set', 'preload=0.5'], 'must exceed the weight'),
])
def test_bad_arguments_name_the_parameter(tmp_path, capsys, argv, message):
    assert study.main(argv + ['--out', str(tmp_path / 'x'), '--quiet']) == 2
    err = capsys.readouterr().err
    assert err.startswith('error: ') and message in err and err.count('error: ') == 1
    assert not (tmp_path / 'x' / 'results.csv').exists()


def test_every_study_parameter_can_be_set():
    """--set accepts every model parameter of the core's table and dt, at a legal value."""
    parser = study.build_parser()
    model = [s.name for s in PARAMETERS.values() if s.group == 'model']
    assert set(STUDY_NAMES) == set(model) | {'dt'}
    for name in STUDY_NAMES:
        spec = PARAMETERS[name]
        value = {bool: 'false', str: (spec.choices or ('x',))[-1]}.get(
            type(spec.default), repr(spec.default))
        args = parser.parse_args(['--set', f'{name}={value}'])
        base, _, _, _ = study.resolve(args)
        assert name in base


def test_presets():
    args = study.build_parser().parse_args(['--preset', 'levels'])
    base, sweeps, _, cycles = study.resolve(args)
    assert base['dt'] == 5e-7 and base['preload'] == 20.0 and cycles == 40000
    assert sweeps[0].name == 'accel_amplitude' and len(sweeps[0].values) == 9
    args = study.build_parser().parse_args(['--preset', 'table1', '--preloads', '17,20'])
    base, sweeps, _, _ = study.resolve(args)
    assert [s.name for s in sweeps] == ['preload'] and sweeps[0].values == [17.0, 20.0]
    assert base['accel_amplitude'] == 750.0 and base['dt'] == 1e-6


def test_resume_refuses_case_options(tmp_path, capsys):
    (tmp_path / 'study.json').write_text('{"argv": ["--preloads", "20"]}')
    assert study.main(['--resume', str(tmp_path), '--preloads', '30']) == 2
    assert 'do not give --preloads' in capsys.readouterr().err
    assert study.main(['--resume', str(tmp_path / 'nothing')]) == 2
    assert 'no study.json' in capsys.readouterr().err


def test_existing_study_folder_is_not_overwritten(tmp_path, capsys):
    (tmp_path / 'results.csv').write_text('case\n')
    assert study.main(['--preloads', '20', '--out', str(tmp_path)]) == 2
    assert '--resume' in capsys.readouterr().err


def test_table1_rows_paper_reference_is_the_paper():
    """The reference used by the comparison and the CI check is Table 1 as printed."""
    assert study.TABLE1_PAPER[20.0] == (25.009, 0.007, 25.1, 2000)
    assert study.TABLE1_PAPER[100.0] == (69.633, 0.004, -30.4, 26650)
    assert len(study.TABLE1_PAPER) == 12
