"""The study command end to end on a tiny sweep (no rclpy)."""

import csv
import os

import pytest

from bolt_vib_ros import study


def test_study_writes_results_plot_and_comparison(tmp_path, capsys):
    out = tmp_path / 'out'
    code = study.main(['--preloads', '40', '--levels', '750', '--cycles', '1500', '--jobs', '2',
                       '--out', str(out), '--quiet', '--no-early-stop'])
    assert code == 0
    with open(out / 'results.csv') as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == list(study.COLUMNS)
    assert len(rows) == 1
    row = rows[0]
    assert float(row['preload_N']) == 40.0 and float(row['dt_s']) == 1e-6
    assert int(row['cycles']) == 1500
    assert abs(float(row['steady_clamp_force_N']) - 39.61) < 0.05
    assert float(row['change_pct']) < 0
    assert row['converged'] in ('true', 'false')
    assert os.path.getsize(out / 'clamp_force.png') > 10000
    assert '| 40 |' in (out / 'comparison.md').read_text()
    assert 'wall time' in capsys.readouterr().out


def test_study_rejects_bad_arguments(tmp_path):
    with pytest.raises(SystemExit, match='preloads'):
        study.main(['--preloads', '20,abc', '--out', str(tmp_path)])
    with pytest.raises(SystemExit, match='dt'):
        study.main(['--preloads', '20', '--dt', '1e-3', '--out', str(tmp_path)])
    with pytest.raises(SystemExit, match='preload'):
        study.main(['--preloads', '-5', '--out', str(tmp_path)])


def test_levels_preset_uses_half_microsecond_step():
    args = study.build_parser().parse_args(['--preset', 'levels'])
    preloads, levels, cycles = study._cases(args)
    assert args.dt == 5e-7 and preloads == [20.0] and len(levels) == 9
