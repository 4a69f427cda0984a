"""The readings of issue 21 (docs/fidelity.md): each model option against a force computed by
hand from the paper's equations at a state where it acts, and equal to the default where it
does not.

The states are built in plain Python from eqs 4-9 (the deflections, penetrations and rates
below are not the kernel's): a bolt on the lower thread flank with the head open or closed,
on the upper flank, or between the flanks. The expected forces are eqs 1-19 by hand.
"""

import math

import pytest

from bolt_vib_ros.core import BoltParameters
from bolt_vib_ros.core.layouts import AUX
from bolt_vib_ros.core.model import bolt_forces

PRELOAD = 12.0          # N, the first Table 1 miss
X_TIGHT = -2.0e-5       # m, a tightened bolt (eq 9 then moves the deflections)
W, WD, WDD = 1.0e-5, 0.1, 300.0     # base displacement (m), velocity (m/s), accel (m/s^2)


def deflections(p, x, w):
    """(delta_i, delta_h, delta_t) in m of eqs 9, 7 and 8 at twist x and base w."""
    sb = math.sin(p.beta)
    gain = sb / (1.0 + p.k_i / p.k_h + p.k_i / p.k_t)
    d_i = p.preload / p.k_i - (x - w * sb) * gain
    d_h = (p.k_i * d_i - p.m_c * p.g) / p.k_h
    d_t = (p.k_h * d_h - p.m_b * p.g) / p.k_t * math.cos(p.beta)
    return d_i, d_h, d_t


def state(p, flank, head_pen, thread_rate, thread_slip, head_slip=None, x=X_TIGHT, w=W,
          wd=WD, flank_pen=2.0e-6, delta_t=None):
    """A state (x, y, z, x', y', z', w, w', w'') placed by hand.

    :param flank: 'upper' (penetration ``flank_pen`` into the upper flank, eq 6), 'lower'
        (``flank_pen`` into the lower flank d_o beyond the upper one's unloaded position)
        or 'free' (half-way between the flanks).
    :param head_pen: head penetration of eq 4 (m; negative = open), its rate zero.
    :param thread_rate: y' - w' cos(beta) (m/s); ``thread_slip`` x' - w' sin(beta) (m/s).
    :param head_slip: x' cos(beta) - y' sin(beta) (m/s); if given, y' is chosen for it and
        ``thread_rate`` is not used.
    :param delta_t: the thread deflection the flank positions refer to (default eq 8 at x).
    """
    sb, cb = math.sin(p.beta), math.cos(p.beta)
    d_i, d_h, d_t = deflections(p, x, w)
    if delta_t is None:
        delta_t = d_t
    rel = {'upper': flank_pen, 'lower': -(p.d_o + flank_pen), 'free': -0.5 * p.d_o}[flank]
    y = rel - delta_t + w * cb
    xd = wd * sb + thread_slip
    if head_slip is None:
        yd = wd * cb + thread_rate
    else:
        yd = (xd * cb - head_slip) / sb
    z = head_pen - d_h + y * cb + x * sb
    zd = yd * cb + xd * sb
    return (x, y, z, xd, yd, zd, w, wd, WDD)


def forces(s, **options):
    """The kernel's output tuple at state ``s`` with model ``options``."""
    return bolt_forces(BoltParameters(preload=PRELOAD, **options).to_array(), *s)


def params():
    return BoltParameters(preload=PRELOAD)


def assert_same(a, b):
    """Every output of the model equal, bit for bit."""
    for name in AUX.names:
        assert a[AUX.index(name)] == b[AUX.index(name)], name


def thread_penetrations(p, s):
    """(upper, lower) penetrations (m) and the upper rate (m/s) of state s, eq 6 by hand."""
    x, y, _, _, yd, _, w, wd, _ = s
    cb = math.cos(p.beta)
    pen = y + deflections(p, x, w)[2] - w * cb
    return pen, -pen - p.d_o, yd - wd * cb


# --- lower_flank_damping -------------------------------------------------------------------

def test_lower_flank_damping_none_drops_c_t_on_the_lower_flank():
    p = params()
    s = state(p, 'lower', head_pen=-1e-6, thread_rate=-0.02, thread_slip=0.01)
    _, lower_pen, rate = thread_penetrations(p, s)
    # Eq 6 mirrored onto the lower flank: N = pen (k_t + c_t pen'), pen' = -(y' - w' cos b).
    damped = lower_pen * (p.k_t + p.c_t * -rate)
    elastic = lower_pen * p.k_t
    assert forces(s)[AUX.thread_normal_force] == pytest.approx(-damped, rel=1e-9)
    r = forces(s, lower_flank_damping='none')
    assert r[AUX.thread_normal_force] == pytest.approx(-elastic, rel=1e-9)
    assert r[AUX.lower_flank] == 1.0
    # Eq 1 with the head open and sliding thread friction (no y part): y'' = -N_t/m_b - g cb.
    assert r[AUX.ydd] == pytest.approx(elastic / p.m_b - p.g * math.cos(p.beta), rel=1e-9)


def test_lower_flank_damping_none_leaves_the_upper_flank_alone():
    p = params()
    for s in (state(p, 'upper', head_pen=1e-6, thread_rate=-0.02, thread_slip=0.01),
              state(p, 'free', head_pen=1e-6, thread_rate=0.05, thread_slip=0.0)):
        assert_same(forces(s, lower_flank_damping='none'), forces(s))


# --- thread_normal_sign ----------------------------------------------------------------------

def test_printed_sign_reverses_sliding_friction_on_the_lower_flank():
    p = params()
    s = state(p, 'lower', head_pen=-1e-6, thread_rate=-0.02, thread_slip=0.01)
    _, lower_pen, rate = thread_penetrations(p, s)
    n_t = -lower_pen * (p.k_t + p.c_t * -rate)        # signed N_t < 0 on the lower flank
    # Eq 17 as printed, thread slip > v_min: F_t = -mu N_it; with N_it < 0 it is +mu |N_t|,
    # along the slip. 'physical' uses |N_t|: -mu |N_t|, against the slip.
    sb = math.sin(p.beta)
    r_default = forces(s)
    assert r_default[AUX.thread_friction_force] == pytest.approx(p.mu_t * n_t, rel=1e-9)
    r = forces(s, thread_normal_sign='printed')
    assert r[AUX.thread_friction_force] == pytest.approx(-p.mu_t * n_t, rel=1e-9)
    # Eq 2, head open: x'' = F_t / m_b - g sin b.
    assert r[AUX.xdd] == pytest.approx(-p.mu_t * n_t / p.m_b - p.g * sb, rel=1e-9)


def test_magnitude_sign_enters_eq19_with_the_size_of_the_lower_flank_force():
    p = params()
    # Lower flank loaded, head closed and in its dead zone, thread sliding: case 3, eq 19.
    s = state(p, 'lower', head_pen=1e-5, thread_rate=0.02, thread_slip=0.001, head_slip=0.0)
    x, y, z, xd, yd, zd, w, wd, _ = s
    sb, cb = math.sin(p.beta), math.cos(p.beta)
    d_i, d_h, d_t = deflections(p, x, w)
    lower_pen = -(y + d_t - w * cb) - p.d_o
    n_t = -lower_pen * (p.k_t + p.c_t * -(yd - wd * cb))
    head_pen = z + d_h - y * cb - x * sb
    n_h = head_pen * (p.k_h + p.c_h * (zd - yd * cb - xd * sb))
    assert abs(xd * cb - yd * sb) <= p.v_min and xd - wd * sb > p.v_min
    f_t = -p.mu_t * abs(n_t)                            # eq 17, thread slip > 0
    for option, n_it in (('physical', n_t), ('magnitude', abs(n_t))):
        f_h = -f_t * cb - n_it * sb                     # eq 19
        assert abs(f_h) < p.mu_hs * n_h                  # stick below breakaway (eq 18)
        r = forces(s, thread_normal_sign=option)
        assert r[AUX.head_normal_force] == pytest.approx(n_h, rel=1e-9)
        assert r[AUX.thread_friction_force] == pytest.approx(f_t, rel=1e-9)
        assert r[AUX.head_friction_force] == pytest.approx(f_h, rel=1e-9)
        # Eq 1: y'' = (-N_t + N_h cos b - F_h sin b) / m_b - g cos b (N_t signed always).
        assert r[AUX.ydd] == pytest.approx((-n_t + n_h * cb - f_h * sb) / p.m_b - p.g * cb,
                                           rel=1e-9)


@pytest.mark.parametrize('option', ['printed', 'magnitude'])
def test_sign_options_leave_the_upper_flank_alone(option):
    p = params()
    for s in (state(p, 'upper', head_pen=1e-5, thread_rate=0.02, thread_slip=0.001,
                    head_slip=0.0),
              state(p, 'upper', head_pen=-1e-6, thread_rate=-0.02, thread_slip=0.01),
              state(p, 'upper', head_pen=1e-6, thread_rate=0.0, thread_slip=0.0,
                    head_slip=0.0)):
        assert_same(forces(s, thread_normal_sign=option), forces(s))


# --- karnopp_open_contact ----------------------------------------------------------------

def test_reduced_case1_with_the_head_open_sticks_the_threads_by_eq16():
    p = params()
    # Upper flank loaded, head open, both slip velocities zero: case 1.
    s = state(p, 'upper', head_pen=-1e-6, thread_rate=0.0, thread_slip=0.0, flank_pen=1e-6)
    sb, cb = math.sin(p.beta), math.cos(p.beta)
    pen, _, _ = thread_penetrations(p, s)
    n_t = pen * p.k_t
    assert abs(s[3] * cb - s[4] * sb) <= p.v_min
    # Printed eqs 12, 10: F_ts = (m_b w'' - N_h + N_t cos b + m_b g) / sin b, far beyond
    # mu_ts N_t, so F_t sits at +mu_ts N_t although the thread is in its dead zone.
    assert (p.m_b * WDD + n_t * cb + p.m_b * p.g) / sb > p.mu_ts * n_t
    assert forces(s)[AUX.thread_friction_force] == pytest.approx(p.mu_ts * n_t, rel=1e-9)
    # Reduced: eq 16 with N_h = F_h = 0, F_t = m_b (w'' + g) sin b, below breakaway, and the
    # bolt then follows the base along the incline, x'' = w'' sin b (eq 2).
    f_t = p.m_b * (WDD + p.g) * sb
    r = forces(s, karnopp_open_contact='reduced')
    assert r[AUX.thread_friction_force] == pytest.approx(f_t, rel=1e-9)
    assert r[AUX.head_friction_force] == 0.0
    assert r[AUX.xdd] == pytest.approx(WDD * sb, rel=1e-9)
    assert r[AUX.thread_mode] == 1                       # MODE_STICK


def test_reduced_case1_with_the_threads_open_leaves_the_head_unloaded():
    p = params()
    s = state(p, 'free', head_pen=1e-6, thread_rate=0.0, thread_slip=0.0)
    sb, cb = math.sin(p.beta), math.cos(p.beta)
    n_h = 1e-6 * p.k_h
    # Printed eq 13 with the unclipped eq 12: F_hs = -F_ts cos b, F_ts = (m_b w'' - N_h +
    # m_b g) / sin b; beyond mu_hs N_h here, so F_h = -mu_hs N_h sign(F_ts cos b).
    f_ts = (p.m_b * WDD - n_h + p.m_b * p.g) / sb
    assert abs(f_ts * cb) > p.mu_hs * n_h
    assert forces(s)[AUX.head_friction_force] == pytest.approx(
        -math.copysign(p.mu_hs * n_h, f_ts), rel=1e-9)
    # Reduced: eq 19 with F_t = N_t = 0 gives F_hs = 0.
    r = forces(s, karnopp_open_contact='reduced')
    assert r[AUX.head_friction_force] == 0.0
    assert r[AUX.thread_friction_force] == 0.0


def test_reduced_case1_leaves_closed_contacts_and_sliding_alone():
    p = params()
    for s in (state(p, 'upper', head_pen=1e-6, thread_rate=0.0, thread_slip=0.0),
              state(p, 'lower', head_pen=1e-6, thread_rate=0.0, thread_slip=0.0,
                    head_slip=0.0),
              state(p, 'upper', head_pen=-1e-6, thread_rate=-0.02, thread_slip=0.01)):
        assert_same(forces(s, karnopp_open_contact='reduced'), forces(s))


# --- contact_tension -------------------------------------------------------------------------

def test_printed_tension_lets_a_fast_separating_flank_pull():
    p = params()
    rate = -0.3                      # below -k_t / c_t = -0.215 m/s: k_t + c_t rate < 0
    s = state(p, 'upper', head_pen=-1e-6, thread_rate=rate, thread_slip=0.01, flank_pen=1e-6)
    pen, _, hand_rate = thread_penetrations(p, s)
    assert hand_rate == pytest.approx(rate, rel=1e-9)
    pull = pen * (p.k_t + p.c_t * hand_rate)         # eq 6 as printed, negative
    assert pull < 0.0
    assert forces(s)[AUX.thread_normal_force] == 0.0
    r = forces(s, contact_tension='printed')
    assert r[AUX.thread_normal_force] == pytest.approx(pull, rel=1e-9)
    # Eq 17 with the limit on |N_t|, thread slip > 0; eq 1 with the head open.
    assert r[AUX.thread_friction_force] == pytest.approx(-p.mu_t * abs(pull), rel=1e-9)
    assert r[AUX.ydd] == pytest.approx(-pull / p.m_b - p.g * math.cos(p.beta), rel=1e-9)


def test_printed_tension_changes_nothing_while_every_force_pushes():
    p = params()
    for s in (state(p, 'upper', head_pen=1e-6, thread_rate=-0.1, thread_slip=0.01),
              state(p, 'lower', head_pen=-1e-6, thread_rate=-0.02, thread_slip=0.0),
              state(p, 'upper', head_pen=1e-6, thread_rate=0.0, thread_slip=0.0)):
        assert_same(forces(s, contact_tension='printed'), forces(s))


# --- deflection_model 'output' ---------------------------------------------------------------

def test_output_deflections_move_the_dynamics_of_frozen_and_the_clamp_of_eq9():
    p = params()
    s = state(p, 'upper', head_pen=1e-6, thread_rate=-0.02, thread_slip=0.01)
    r = forces(s, deflection_model='output')
    frozen = forces(s, deflection_model='frozen')
    for name in ('xdd', 'ydd', 'zdd', 'thread_normal_force', 'head_normal_force',
                 'base_normal_force', 'thread_friction_force', 'head_friction_force'):
        assert r[AUX.index(name)] == frozen[AUX.index(name)], name
    d_i = deflections(p, s[0], s[6])[0]
    assert r[AUX.clamp_force] == pytest.approx(p.k_i * d_i, rel=1e-12)
    assert abs(r[AUX.clamp_force] - forces(s)[AUX.clamp_force]) < 1e-9


def test_output_deflections_equal_the_paper_with_no_twist():
    p = params()
    s = state(p, 'upper', head_pen=1e-6, thread_rate=-0.02, thread_slip=0.01, x=0.0, w=0.0)
    assert_same(forces(s, deflection_model='output'), forces(s))


# --- lower_flank_reference ------------------------------------------------------------------

def test_preload_reference_keeps_the_lower_flank_where_the_preload_put_it():
    p = params()
    d_t0 = deflections(p, 0.0, 0.0)[2]
    # x = -2 mm: the twist of a 12 N joint tightened by about 9 N (eq 9, k_i gain x).
    s = state(p, 'lower', head_pen=-1e-6, thread_rate=-0.02, thread_slip=0.01, x=-2e-3,
              delta_t=d_t0)
    x, y, _, _, yd, _, w, wd, _ = s
    cb = math.cos(p.beta)
    d_t = deflections(p, x, w)[2]
    assert d_t - d_t0 > 1e-7                     # the tightened bolt's eq 8 moved delta_t
    rate = -(yd - wd * cb)
    fixed = -(y + d_t0 - w * cb) - p.d_o         # 2e-6 m by construction
    moving = -(y + d_t - w * cb) - p.d_o
    assert fixed == pytest.approx(2e-6, rel=1e-6)
    assert forces(s)[AUX.thread_normal_force] == pytest.approx(
        -moving * (p.k_t + p.c_t * rate), rel=1e-7)
    r = forces(s, lower_flank_reference='preload')
    assert r[AUX.thread_normal_force] == pytest.approx(-fixed * (p.k_t + p.c_t * rate),
                                                       rel=1e-7)


def test_preload_reference_leaves_the_upper_flank_and_the_untwisted_bolt_alone():
    p = params()
    assert_same(forces(state(p, 'upper', head_pen=1e-6, thread_rate=-0.02, thread_slip=0.01),
                       lower_flank_reference='preload'),
                forces(state(p, 'upper', head_pen=1e-6, thread_rate=-0.02,
                             thread_slip=0.01)))
    s = state(p, 'lower', head_pen=-1e-6, thread_rate=-0.02, thread_slip=0.01, x=0.0, w=0.0)
    a, b = forces(s, lower_flank_reference='preload'), forces(s)
    for name in AUX.names:
        assert a[AUX.index(name)] == pytest.approx(b[AUX.index(name)], rel=1e-9, abs=1e-12)


def test_every_option_row_is_a_model_choice_whose_default_is_todays():
    from bolt_vib_ros.core.parameters import PARAMETERS
    today = {'lower_flank_damping': 'c_t', 'thread_normal_sign': 'physical',
             'karnopp_open_contact': 'eq12', 'contact_tension': 'clip',
             'lower_flank_reference': 'current', 'deflection_model': 'paper'}
    for name, default in today.items():
        spec = PARAMETERS[name]
        assert spec.group == 'model' and spec.default == default and default in spec.choices
    assert 'output' in PARAMETERS['deflection_model'].choices
