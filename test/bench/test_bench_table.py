"""The bench's issue 20 table (bench/kernel.py ``issue_table``): each figure with the load
average it was measured at, labelled LOADED above ``LOADED_ABOVE``; no timing here."""

from bolt_vib_ros.bench import kernel


def _result(load):
    node = dict(available=True, fast=dict(achieved_rtf=9.0), rtf1=dict(cpu_fraction=0.2),
                fast_vs_kernel=0.75)
    return dict(kernels=dict(default=dict(rtf=12.0), baseline_hybrid=dict(rtf=8.0)),
                node=node, first_sample=dict(cold_s=30.0, warm_s=2.0),
                studies=dict(wall_s=205.4, ok=True),
                baseline_studies=dict(wall_s=190.0, ok=False),
                loads=dict(default=(0.5, 0.7), baseline_hybrid=(load, 0.5), node=(0.2, 0.3),
                           first_sample=(0.3, 0.4), studies=(1.0, 1.2),
                           baseline_studies=(1.1, 1.3)))


def test_rows_carry_the_figures_and_their_load():
    rows = kernel.issue_table(_result(0.6))
    assert [r[0].split(',')[0] for r in rows] == [
        'default integrator', 'node as fast as possible / kernel',
        'node at rtf 1', 'make ci-studies wall time', 'first sample after start']
    assert rows[0][1:] == ('12.00x (load 0.5-0.7)', '8.00x (load 0.6-0.5)', '>= 25x')
    assert rows[1][1] == '75% (9.00x; load 0.2-0.3)'
    assert rows[2][1] == '20.0% (load 0.2-0.3)'
    assert rows[3][1:] == ('205 s (load 1.0-1.2)', '190 s CHECK FAILED (load 1.1-1.3)',
                           '<= 60 s')
    assert rows[4][1] == '30.0 s / 2.00 s (load 0.3-0.4)'
    assert rows[4][3] == '<= 10 s / <= 1 s'
    assert rows[1][2] == rows[2][2] == rows[4][2] == '-'      # no baseline node run


def test_studies_row_without_studies_says_how_to_get_it():
    result = _result(0.6)
    del result['studies'], result['baseline_studies']
    assert kernel.issue_table(result)[3][1:3] == ('- (--studies)', '- (--studies)')


def test_a_figure_from_a_loaded_machine_is_labelled():
    rows = kernel.issue_table(_result(kernel.LOADED_ABOVE + 0.1))
    assert rows[0][2].endswith('LOADED)') and 'LOADED' not in rows[0][1]
