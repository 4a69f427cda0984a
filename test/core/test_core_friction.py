"""Oracles for ``model.bolt_forces``: the Karnopp friction law computed by hand (issue 19, 8a).

Each case is a state chosen by hand to put the thread and the head in one Karnopp case
(paper eqs 10-19: both in the dead zone, only the thread, only the head, neither), with
the thread on its upper flank, on the lower flank or in the clearance between them, and
the head and base contacts open or closed. The expected forces are computed here from the
paper's equations 1-19 (``../shared/paper/basava-hess-axial-vibration.md``) and, where the
paper is silent, from the project's written reading (docs/model.md: the lower flank across
``d_o``, a contact that never pulls, ``thread_slip_coefficient``, ``lower_flank_friction``),
never from the model's code; the model's forces must agree to 1e-12 relative (its
accelerations to 1e-12 of the forces that make them, over the mass). Which case applies
is declared by hand per state and checked against the paper's conditions before the
model is asked, so a state that drifted out of its case fails loudly rather than testing
something else.

Units SI: m, m/s, m/s^2, N. Paper values (section 3) at 20 N unless a case says otherwise;
at rest there the thread penetration is delta_t = 6.93e-7 m (N_t = 19.40 N) and the head
penetration delta_h = 9.64e-7 m (N_h = 19.52 N).
"""

from dataclasses import dataclass, field
import inspect
import math

import pytest

from bolt_vib_ros.core import BoltParameters
from bolt_vib_ros.core.model import bolt_forces

#: The arguments of ``bolt_forces`` by name (the call adapts to its signature, so that an
#: argument added or removed elsewhere, e.g. ``m_c``, needs no change here).
_ARGS = tuple(inspect.signature(getattr(bolt_forces, 'py_func', bolt_forces)).parameters)
#: The names of ``bolt_forces``'s return tuple, in its documented order.
_OUT = ('xdd', 'ydd', 'zdd', 'clamp', 'N_t', 'N_h', 'N_i', 'F_t', 'F_h', 'mode_t', 'mode_h',
        'lower_flank', 'regime')
#: Friction modes as documented in the sample layout: 0 open, 1 stick, 2 slip.
OPEN, STICK, SLIP = 0, 1, 2
REL = 1e-12


def model_forces(b, s):
    """Call ``bolt_forces`` at state ``s`` (dict) with parameters ``b``; dict by ``_OUT``."""
    values = dict(s, p=b.to_array(), m_b=b.m_b, m_c=b.m_c)
    out = bolt_forces(*(values[name] for name in _ARGS))
    return dict(zip(_OUT, out))


# ---------------------------------------------------------------------------------------
# The paper's equations, written out.

def deflections(b, x, w):
    """Static deflections (delta_i, delta_h, delta_t) in m at twist x and base w, eqs 9, 7, 8
    ('paper' deflection model: eq 9 re-evaluated with the current x and w; 'frozen': the
    pre-loaded delta_i = P / k_i, docs/model.md)."""
    sb = math.sin(b.beta)
    delta_i = b.preload / b.k_i
    if b.deflection_model == 'paper':
        delta_i -= (x - w * sb) * sb / (1.0 + b.k_i / b.k_h + b.k_i / b.k_t)
    delta_h = (b.k_i * delta_i - b.m_c * b.g) / b.k_h
    delta_t = (b.k_h * delta_h - b.m_b * b.g) / b.k_t * math.cos(b.beta)
    return delta_i, delta_h, delta_t


def contact(pen, rate, k, c):
    """A contact of eqs 4-6: pen (k + c rate) while pen > 0; it never pulls (docs/model.md)."""
    if pen <= 0.0:
        return 0.0
    return max(0.0, pen * (k + c * rate))


def normal_forces(b, s):
    """Normal forces in N at state ``s``: eqs 4-6 and the lower flank of docs/model.md.

    :returns: dict with ``N_h`` (eq 4), ``N_i`` (eq 5), ``upper`` (eq 6), ``lower`` (the
        flank reached across d_o), ``N_t`` = upper - lower (signed, along -y on the bolt,
        used in eqs 1, 12, 13, 16, 19) and ``N_abs`` = |N_t| for the friction limits (the
        lower flank only with ``lower_flank_friction``), ``delta_i``.
    """
    sb, cb = math.sin(b.beta), math.cos(b.beta)
    delta_i, delta_h, delta_t = deflections(b, s['x'], s['w'])
    pen_h = s['z'] + delta_h - s['y'] * cb - s['x'] * sb
    rate_h = s['zd'] - s['yd'] * cb - s['xd'] * sb
    pen_i = s['w'] + delta_i - s['z']
    rate_i = s['wd'] - s['zd']
    pen_t = s['y'] + delta_t - s['w'] * cb
    rate_t = s['yd'] - s['wd'] * cb
    upper = contact(pen_t, rate_t, b.k_t, b.c_t)
    lower = contact(-pen_t - b.d_o, -rate_t, b.k_t, b.c_t)
    return dict(N_h=contact(pen_h, rate_h, b.k_h, b.c_h), N_i=contact(pen_i, rate_i, b.k_i,
                b.c_i), upper=upper, lower=lower, N_t=upper - lower,
                N_abs=upper + (lower if b.lower_flank_friction else 0.0), delta_i=delta_i,
                pen_t=pen_t, pen_h=pen_h, pen_i=pen_i)


def slip_velocities(b, s):
    """Thread and head sliding velocities in m/s, the arguments of eqs 10-11 and 14, 17."""
    sb, cb = math.sin(b.beta), math.cos(b.beta)
    return s['xd'] - s['wd'] * sb, s['xd'] * cb - s['yd'] * sb


def limited(stick_force, mu, normal):
    """The three rows of eqs 10, 11, 15, 18: (force, outcome 'stick', 'break+' or 'break-');
    'open' when the normal force is zero (the limit is zero, so is the force)."""
    limit = mu * normal
    if normal == 0.0:
        return (limit if stick_force >= limit else -limit), 'open'
    if abs(stick_force) < abs(limit):
        return stick_force, 'stick'
    if stick_force <= -limit:
        return -limit, 'break-'
    return limit, 'break+'


def sliding(velocity, mu, normal):
    """Eqs 14 and 17: friction mu N opposing the sliding velocity; (force, outcome)."""
    if normal == 0.0:
        return 0.0, 'open'
    if velocity > 0.0:
        return -mu * normal, 'slide-'
    return mu * normal, 'slide+'


def paper_friction(b, s, n, karnopp):
    """Friction forces (F_t, F_h) in N and their outcomes by the paper's Karnopp case.

    ``karnopp`` is declared by hand: 1 both threads and head stick (eqs 10-13), 2 only the
    threads (eqs 14-16), 3 only the head (eqs 17-19), 4 both slip (eqs 14, 17). F_t1, F_it
    and F_t of the transcription are one quantity, N_it is N_t.
    """
    sb, cb = math.sin(b.beta), math.cos(b.beta)
    v_t, v_h = slip_velocities(b, s)
    N_t, N_abs, N_h = n['N_t'], n['N_abs'], n['N_h']
    m_b, g, wdd = b.m_b, b.g, s['wdd']
    mu_t = b.mu_t if b.thread_slip_coefficient == 'mu_t' else b.mu_ts   # eq 17's coefficient
    if karnopp == 1:
        F_its = (1.0 / sb) * (m_b * wdd - N_h + N_t * cb + m_b * g)           # eq 12
        F_t, thread = limited(F_its, b.mu_ts, N_abs)                           # eq 10
        F_hs = -F_its * cb - N_t * sb                                          # eq 13
        F_h, head = limited(F_hs, b.mu_hs, N_h)                                # eq 11
    elif karnopp == 2:
        F_h, head = sliding(v_h, b.mu_h, N_h)                                  # eq 14
        F_its = m_b * wdd * sb - N_h * sb - F_h * cb + m_b * g * sb           # eq 16
        F_t, thread = limited(F_its, b.mu_ts, N_abs)                           # eq 15
    elif karnopp == 3:
        F_t, thread = sliding(v_t, mu_t, N_abs)                                # eq 17
        F_hs = -F_t * cb - N_t * sb                                            # eq 19
        F_h, head = limited(F_hs, b.mu_hs, N_h)                                # eq 18
    else:
        F_h, head = sliding(v_h, b.mu_h, N_h)                                  # eq 14
        F_t, thread = sliding(v_t, mu_t, N_abs)                                # eq 17
    return F_t, F_h, thread, head


def paper_accelerations(b, n, F_t, F_h):
    """Eqs 1-3: (xdd, ydd, zdd) in m/s^2 and the force scale of each (N) for tolerances."""
    sb, cb = math.sin(b.beta), math.cos(b.beta)
    N_t, N_h, N_i = n['N_t'], n['N_h'], n['N_i']
    ydd = (-N_t + N_h * cb - F_h * sb - b.m_b * b.g * cb) / b.m_b            # eq 1
    xdd = (F_t + N_h * sb + F_h * cb - b.m_b * b.g * sb) / b.m_b             # eq 2
    zdd = (-N_h + N_i - b.m_c * b.g) / b.m_c                                  # eq 3
    scale_b = abs(N_t) + abs(N_h) + abs(F_t) + abs(F_h) + b.m_b * b.g
    return (xdd, ydd, zdd), (scale_b / b.m_b, scale_b / b.m_b,
                             (abs(N_h) + abs(N_i) + b.m_c * b.g) / b.m_c)


# ---------------------------------------------------------------------------------------
# Placing a state by its penetrations and velocities.

def place(b, pen_t, pen_h=None, pen_i=None, x=0.0, w=0.0, xd=0.0, yd=0.0, zd=0.0, wd=0.0,
          wdd=0.0):
    """A state with thread penetration ``pen_t`` (m, eq 6's first factor; below -d_o the
    lower flank) and head penetration ``pen_h`` (eq 4) or base penetration ``pen_i``
    (eq 5; the other one follows from z), at twist ``x`` and base ``w``."""
    sb, cb = math.sin(b.beta), math.cos(b.beta)
    delta_i, delta_h, delta_t = deflections(b, x, w)
    y = pen_t - delta_t + w * cb
    z = (pen_h - delta_h + y * cb + x * sb) if pen_i is None else (w + delta_i - pen_i)
    return dict(x=x, y=y, z=z, xd=xd, yd=yd, zd=zd, w=w, wd=wd, wdd=wdd)


#: Velocity sets (m/s) that put the interfaces in a Karnopp case (v_min = 1e-4 m/s).
#: Both in the dead zone: bolt and component move with the base (w' = 0.2 m/s, the bolt
#: along the incline at w' sin(beta) + 4e-5): v_t = 4e-5, v_h = 4e-5 cos(beta).
WITH_BASE = dict(wd=0.2, xd=0.2 * math.sin(0.05) + 4e-5, yd=0.2 * math.cos(0.05), zd=0.2)
#: Thread in the dead zone (x' = w' = 0), head sliding: y' = -+0.01 gives v_h = +-5e-4.
HEAD_SLIDES_POS = dict(yd=-0.01, zd=-0.01)
HEAD_SLIDES_NEG = dict(yd=0.01, zd=0.01)
#: Head in the dead zone (x' = y' = 0), thread sliding: the base moves under a still
#: bolt, w' = -+0.01 gives v_t = +-5e-4; the component moves with the base.
THREAD_SLIDES_POS = dict(wd=-0.01, zd=-0.01)
THREAD_SLIDES_NEG = dict(wd=0.01, zd=0.01)
#: Both sliding: x' = 1e-3 (v_t = 1e-3, v_h = 1e-3 cos(beta)); with y' = 0.04 the head
#: slides the other way (v_h = 1e-3 cos(beta) - 0.04 sin(beta) = -1.0e-3).
BOTH_SLIDE_POS = dict(xd=1e-3)
BOTH_SLIDE_MIXED = dict(xd=1e-3, yd=0.04)
BOTH_SLIDE_NEG = dict(xd=-1e-3)

#: Rest penetrations at 20 N (m), and the lower flank 2e-7 m beyond the clearance.
PEN_T = 6.93e-7
PEN_H = 9.64e-7
LOWER = -1.5e-5 - 2e-7


def wdd_case1(b, s, stick_force):
    """Base acceleration (m/s^2) that makes eq 12's thread stick force ``stick_force`` (N)."""
    n = normal_forces(b, s)
    sb, cb = math.sin(b.beta), math.cos(b.beta)
    return (stick_force * sb + n['N_h'] - n['N_t'] * cb - b.m_b * b.g) / b.m_b


@dataclass
class Case:
    """One hand-chosen state and what the paper says happens there.

    :ivar karnopp: the paper's case (1 both stick, 2 threads, 3 head, 4 both slip).
    :ivar thread, head: the outcome: 'stick' (below breakaway), 'break+'/'break-' (dead
        zone, at +- the static limit), 'slide+'/'slide-' (sliding, friction +- mu N), 'open'.
    :ivar flank: where the bolt thread is: 'upper' (eq 6 penetration > 0), 'lower' (beyond
        the clearance d_o) or 'clearance' (between the flanks, no thread force).
    :ivar head_closed, base_closed: whether eq 4's and eq 5's forces are positive.
    """

    name: str
    karnopp: int
    thread: str
    head: str
    flank: str
    head_closed: bool
    base_closed: bool
    state: object          # callable(b) -> state dict
    params: dict = field(default_factory=dict)

    def parameters(self):
        return BoltParameters(**self.params)


def _case1(pen_t, pen_h, stick_force, **kw):
    """A case-1 state moving with the base whose eq-12 stick force is ``stick_force`` (N)."""
    def build(b):
        s = place(b, pen_t, pen_h, **WITH_BASE, **kw)
        s['wdd'] = wdd_case1(b, s, stick_force)
        return s
    return build


def _at(pen_t, pen_h=None, velocities=None, **kw):
    return lambda b: place(b, pen_t, pen_h, **(velocities or {}), **kw)


CASES = [
    # --- Case 1, both in the dead zone (eqs 10-13), the bolt moving with the base. -------
    # At rest the thread carries F = -(N_h - m_b g) sin(beta) = -0.97 N of its 4.27 N limit;
    # a base acceleration of 7.5 m/s^2 sets eq 12 to +0.5 N, and eq 13 then asks
    # -0.5 cos(beta) - N_t sin(beta) = -1.47 N of the head's 4.29 N: both stick.
    # (Twisted by 10 um, the base 60 um below its mean: eqs 5, 6 and 9 see x and w.)
    Case('case1 both stick', 1, 'stick', 'stick', 'upper', True, True,
         _case1(PEN_T, PEN_H, 0.5, x=1e-5, w=-6e-5)),
    # Thread lighter (N_t = 9.7 N, limit 2.13 N), head 15.6 N (limit 3.43 N): eq 12 set to
    # 2.5 N breaks the thread away (F_t = +mu_ts N_t); eq 13, with the unclipped 2.5 N as
    # printed, asks -2.98 N of the head: it sticks.
    Case('case1 thread breaks away up, head sticks', 1, 'break+', 'stick', 'upper', True,
         True, _case1(0.5 * PEN_T, 0.8 * PEN_H, 2.5)),
    # Light contacts (N_t = 2.0 N, limit 0.44; N_h = 1.0 N, limit 0.22): eq 12 at 0.3 N
    # sticks, eq 13 asks -0.3 cos(beta) - 0.1 = -0.40 N of the head: it breaks away down.
    Case('case1 thread sticks, head breaks away down', 1, 'stick', 'break-', 'upper', True,
         True, _case1(0.103 * PEN_T, 0.0513 * PEN_H, 0.3)),
    # Rest contacts, the base decelerating at -300 m/s^2: eq 12 gives -58.6 N, far below
    # -4.27 N (F_t = -mu_ts N_t), and eq 13 +57.6 N, far above +4.29 N (F_h = +mu_hs N_h).
    Case('case1 thread breaks away down, head up', 1, 'break-', 'break+', 'upper', True,
         True, lambda b: place(b, PEN_T, PEN_H, **WITH_BASE, wdd=-300.0)),
    # The thread in the clearance (half of d_o from either flank): no normal force, no
    # friction; eq 12 is -369 N at 100 m/s^2, so eq 13 breaks the head away up.
    Case('case1 thread in the clearance, head breaks away', 1, 'open', 'break+', 'clearance',
         True, True, lambda b: place(b, -0.75e-5, PEN_H, **WITH_BASE, wdd=100.0)),
    # The head lifted off by 0.1 um: no head force; eq 12 at 200 m/s^2 is +428 N: the
    # thread breaks away up.
    Case('case1 head open, thread breaks away', 1, 'break+', 'open', 'upper', False, True,
         lambda b: place(b, PEN_T, -1e-7, **WITH_BASE, wdd=200.0)),
    # Lower flank 0.2 um deep (N_t = -5.6 N, limit 1.23 N), head open: the base lifts the
    # bolt through the lower flank at about 577 m/s^2; eq 12 set to 0.8 N sticks.
    Case('case1 lower flank sticks, head open', 1, 'stick', 'open', 'lower', False, True,
         _case1(LOWER, -1e-7, 0.8)),
    # Lower flank 0.05 um deep (N_t = -1.40 N, limit 0.31 N), head 2.5 N (limit 0.55 N):
    # eq 12 at -0.35 N breaks the thread away down; eq 13 asks 0.35 cos(beta) + 1.40
    # sin(beta) = 0.42 N of the head (the signed N_t): it sticks.
    Case('case1 lower flank breaks away down, head sticks', 1, 'break-', 'stick', 'lower',
         True, True, _case1(-1.5e-5 - 5e-8, 0.128 * PEN_H, -0.35)),
    # Lower flank without friction (lower_flank_friction false): the thread's limit is
    # zero, so F_t = 0 whatever eq 12 asks; eq 13 still sees the signed N_t.
    Case('case1 lower flank frictionless', 1, 'open', 'stick', 'lower', True, True,
         _case1(-1.5e-5 - 5e-8, 0.128 * PEN_H, -0.35),
         params=dict(lower_flank_friction=False)),

    # --- Case 2, threads stick, head slides (eqs 14-16). ----------------------------------
    # y' = -0.01: v_h = +5e-4, F_h = -mu_h N_h = -3.9 N; eq 16 gives about
    # -N_h sin(beta) - F_h cos(beta) = +2.9 N, inside the thread's 4.07 N (N_t 18.5 N with
    # the rate's damping): the thread sticks.
    Case('case2 thread sticks, head slides', 2, 'stick', 'slide-', 'upper', True, True,
         _at(PEN_T, PEN_H, HEAD_SLIDES_POS, wdd=-200.0)),
    # The same with half the thread penetration (limit 2.0 N): 2.9 N breaks it away up.
    Case('case2 thread breaks away up, head slides', 2, 'break+', 'slide-', 'upper', True,
         True, _at(0.5 * PEN_T, PEN_H, HEAD_SLIDES_POS, wdd=-200.0)),
    # y' = +0.01: v_h = -5e-4, F_h = +3.9 N; eq 16 about -4.7 N: beyond the rest thread's
    # -4.47 N (N_t 20.3 N with the rate's damping; breaks away down), inside the -6.7 N of
    # 1.5 times its penetration.
    Case('case2 thread breaks away down, head slides the other way', 2, 'break-', 'slide+',
         'upper', True, True, _at(PEN_T, PEN_H, HEAD_SLIDES_NEG, wdd=300.0)),
    Case('case2 thread sticks, head slides the other way', 2, 'stick', 'slide+', 'upper',
         True, True, _at(1.5 * PEN_T, PEN_H, HEAD_SLIDES_NEG, wdd=300.0)),
    # Head open: eq 16 is m_b (w'' + g) sin(beta) = -0.043 N, the thread sticks.
    Case('case2 head open, thread sticks', 2, 'stick', 'open', 'upper', False, True,
         _at(PEN_T, -1e-7, HEAD_SLIDES_POS, wdd=-100.0)),
    # Lower flank 0.2 um deep (N_t = -5.9 N, limit 1.29 N): eq 16's 2.9 N breaks it away.
    Case('case2 lower flank breaks away, head slides', 2, 'break+', 'slide-', 'lower', True,
         True, _at(LOWER, PEN_H, HEAD_SLIDES_POS, wdd=100.0)),
    # Upper flank penetrated but separating at y' - w' cos(beta) = -0.3 m/s: k_t + c_t rate
    # < 0, so the contact does not pull (N_t = 0, docs/model.md): the thread is open.
    Case('case2 thread separating fast, head slides', 2, 'open', 'slide-', 'upper', True,
         True, _at(PEN_T, PEN_H, dict(yd=-0.3, zd=-0.3))),

    # --- Case 3, head sticks, threads slide (eqs 17-19). ----------------------------------
    # w' = -0.01 under a still bolt: v_t = +5e-4, F_t = -mu_t N_t = -4.1 N (N_t 20.3 N with
    # the damping of the rate +0.01); eq 19: 4.1 cos(beta) - 20.3 sin(beta) = +3.0 N of the
    # head's 4.28 N: it sticks.
    Case('case3 thread slides, head sticks', 3, 'slide-', 'stick', 'upper', True, True,
         _at(PEN_T, PEN_H, THREAD_SLIDES_POS, wdd=400.0, x=-2e-5, w=5e-5)),
    # Eq 17 as printed (mu_ts for sliding, thread_slip_coefficient 'mu_ts').
    Case('case3 thread slides with mu_ts (eq 17 as printed)', 3, 'slide-', 'stick', 'upper',
         True, True, _at(PEN_T, PEN_H, THREAD_SLIDES_POS, wdd=400.0),
         params=dict(thread_slip_coefficient='mu_ts')),
    # w' = +0.01: F_t = +mu_t N_t; eq 19: -(0.2 cos(beta) + sin(beta)) N_t = -4.6 N beyond
    # the head's 4.31 N: it breaks away down.
    Case('case3 thread slides the other way, head breaks away down', 3, 'slide+', 'break-',
         'upper', True, True, _at(PEN_T, PEN_H, THREAD_SLIDES_NEG, wdd=-400.0)),
    # A light head (N_h 5.8 N, limit 1.28 N) against eq 19's +3.0 N: breaks away up.
    Case('case3 thread slides, light head breaks away up', 3, 'slide-', 'break+', 'upper',
         True, True, _at(PEN_T, 0.3 * PEN_H, THREAD_SLIDES_POS)),
    # The thread in the clearance: no thread force, eq 19 is 0: the head sticks at 0 N.
    Case('case3 thread in the clearance, head sticks', 3, 'open', 'stick', 'clearance', True,
         True, _at(-0.75e-5, PEN_H, THREAD_SLIDES_POS)),
    # Lower flank 0.2 um (N_t = -5.3 N): F_t = -mu_t |N_t| = -1.07 N; eq 19 with the signed
    # N_t: 1.07 cos(beta) + 5.3 sin(beta) = 1.33 N of the head's 4.28 N: it sticks.
    Case('case3 lower flank slides, head sticks', 3, 'slide-', 'stick', 'lower', True, True,
         _at(LOWER, PEN_H, THREAD_SLIDES_POS, wdd=-700.0)),
    Case('case3 lower flank frictionless, head sticks', 3, 'open', 'stick', 'lower', True,
         True, _at(LOWER, PEN_H, THREAD_SLIDES_POS), params=dict(lower_flank_friction=False)),
    # Head open: F_h = 0 whatever eq 19 asks.
    Case('case3 thread slides, head open', 3, 'slide+', 'open', 'upper', False, True,
         _at(PEN_T, -1e-7, THREAD_SLIDES_NEG)),

    # --- Case 4, both slide (eqs 14 and 17). ----------------------------------------------
    Case('case4 both slide', 4, 'slide-', 'slide-', 'upper', True, True,
         _at(PEN_T, PEN_H, BOTH_SLIDE_POS, wdd=500.0)),
    Case('case4 both slide the other way', 4, 'slide+', 'slide+', 'upper', True, True,
         _at(PEN_T, PEN_H, BOTH_SLIDE_NEG, wdd=-500.0)),
    Case('case4 thread and head slide opposite ways', 4, 'slide-', 'slide+', 'upper', True,
         True, _at(PEN_T, PEN_H, BOTH_SLIDE_MIXED)),
    Case('case4 both slide, eq 17 as printed', 4, 'slide-', 'slide-', 'upper', True, True,
         _at(PEN_T, PEN_H, BOTH_SLIDE_POS), params=dict(thread_slip_coefficient='mu_ts')),
    Case('case4 lower flank and head slide', 4, 'slide-', 'slide-', 'lower', True, True,
         _at(LOWER, PEN_H, BOTH_SLIDE_POS, wdd=250.0)),
    Case('case4 lower flank slides, head open', 4, 'slide+', 'open', 'lower', False, True,
         _at(LOWER, -1e-7, BOTH_SLIDE_NEG)),
    Case('case4 lower flank frictionless', 4, 'open', 'slide-', 'lower', True, True,
         _at(LOWER, PEN_H, BOTH_SLIDE_POS), params=dict(lower_flank_friction=False)),
    # deflection_model 'frozen' (docs/model.md): delta_i = P / k_i whatever x and w, and
    # F_c = k_i (w + delta_i - z); twisted by 0.1 mm.
    Case('case4 both slide, frozen deflections', 4, 'slide-', 'slide-', 'upper', True, True,
         _at(PEN_T, PEN_H, BOTH_SLIDE_POS, x=1e-4, w=3e-5),
         params=dict(deflection_model='frozen')),
    Case('case4 thread in the clearance, head slides', 4, 'open', 'slide-', 'clearance', True,
         True, _at(-0.75e-5, PEN_H, BOTH_SLIDE_POS)),

    # --- The component off the base (eq 5 open). ------------------------------------------
    # At 20 N the base contact opens only when the bolt has loosened: eq 9 lowers delta_i
    # by 0.0497 x and the bolt rises by x sin(beta), so at x = 2.65 mm (0.84 rad) the
    # component, 0.2 um off the base, still presses on the head (about 0.5 um); at 2.75 mm
    # it floats between the base and the head. Both slide.
    Case('base open, head closed, both slide', 4, 'slide-', 'slide-', 'upper', True, False,
         lambda b: place(b, 3e-7, pen_i=-2e-7, x=2.65e-3, **BOTH_SLIDE_POS)),
    Case('base open, head closed, both stick', 1, 'stick', 'stick', 'upper', True, False,
         _case1(3e-7, None, 0.3, pen_i=-2e-7, x=2.65e-3)),
    Case('base and head open, thread slides', 3, 'slide-', 'open', 'upper', False, False,
         lambda b: place(b, 3e-7, pen_i=-2e-7, x=2.75e-3, **THREAD_SLIDES_POS)),
]


def _check_declared_case(case, b, s, n):
    """The state really is in the declared Karnopp case, contacts and flank (eqs 4-6, 10-11)."""
    v_t, v_h = slip_velocities(b, s)
    thread_dead = -b.v_min <= v_t <= b.v_min
    head_dead = -b.v_min <= v_h <= b.v_min
    assert (thread_dead, head_dead) == {1: (True, True), 2: (True, False),
                                        3: (False, True), 4: (False, False)}[case.karnopp]
    # The flank by position (a penetrated flank separating fast pushes with 0 N).
    flank = ('upper' if n['pen_t'] > 0 else 'lower' if -n['pen_t'] - b.d_o > 0
             else 'clearance')
    assert flank == case.flank
    assert n['upper'] == 0.0 or flank == 'upper'
    assert n['lower'] == 0.0 or flank == 'lower'
    assert (n['N_h'] > 0.0) == case.head_closed
    assert (n['N_i'] > 0.0) == case.base_closed


def _mode(outcome):
    return {'open': OPEN, 'stick': STICK}.get(outcome, SLIP)


@pytest.mark.parametrize('case', CASES, ids=lambda c: c.name)
def test_bolt_forces_match_the_papers_equations(case):
    b = case.parameters()
    s = case.state(b)
    n = normal_forces(b, s)
    _check_declared_case(case, b, s, n)
    F_t, F_h, thread, head = paper_friction(b, s, n, case.karnopp)
    assert (thread, head) == (case.thread, case.head), 'the state is not in its case'
    got = model_forces(b, s)
    # Normal forces (eqs 4-6, lower flank), friction (eqs 10-19), clamp force (eq 9).
    assert got['N_h'] == pytest.approx(n['N_h'], rel=REL, abs=0.0)
    assert got['N_i'] == pytest.approx(n['N_i'], rel=REL, abs=0.0)
    assert got['N_t'] == pytest.approx(n['N_t'], rel=REL, abs=0.0)
    assert got['F_t'] == pytest.approx(F_t, rel=REL, abs=0.0)
    assert got['F_h'] == pytest.approx(F_h, rel=REL, abs=0.0)
    clamp = b.k_i * n['delta_i']                                    # F_c = k_i delta_i
    if b.deflection_model == 'frozen':
        clamp = b.k_i * (s['w'] + n['delta_i'] - s['z'])             # docs/model.md
    assert got['clamp'] == pytest.approx(clamp, rel=REL, abs=0.0)
    # Accelerations (eqs 1-3), relative to the forces that make them.
    want, scale = paper_accelerations(b, n, F_t, F_h)
    for key, value, sc in zip(('xdd', 'ydd', 'zdd'), want, scale):
        assert abs(got[key] - value) <= REL * sc, key
    assert (got['mode_t'], got['mode_h']) == (_mode(thread), _mode(head))
    assert got['lower_flank'] == (1.0 if n['lower'] > 0.0 else 0.0)


def _holds_still(case):
    """Cases whose stick force the paper derives for the forces actually acting: case 1 with
    both sticking, case 2 with the thread sticking, case 3 with the head sticking."""
    if case.karnopp == 1:
        return case.thread == case.head == 'stick'
    return (case.karnopp == 2 and case.thread == 'stick') or (
        case.karnopp == 3 and case.head == 'stick')


@pytest.mark.parametrize('case', [c for c in CASES if _holds_still(c)], ids=lambda c: c.name)
def test_stick_holds_the_interface_still(case):
    """Physics, not the print: Karnopp's stick force is the one that zeroes the sticking
    interface's relative acceleration (the thread's x'' - w'' sin(beta); the head's
    circumferential x'' cos(beta) - y'' sin(beta); both: the bolt moves with the base,
    y'' = w'' cos(beta)). Checks the printed eqs 12, 13, 16 and 19 and the model at once.

    Not in case 1 when one interface gives way (breakaway or open contact): eqs 12-13 are
    the forces for both sticking, and the paper keeps them (eq 13 with the unclipped F_its)
    when the other is clipped, so the "sticking" one is not held still there (report of
    issue 19, item 8).
    """
    b = case.parameters()
    s = case.state(b)
    got = model_forces(b, s)
    n = normal_forces(b, s)
    scale = paper_accelerations(b, n, got['F_t'], got['F_h'])[1][0]
    sb, cb = math.sin(b.beta), math.cos(b.beta)
    if case.thread == 'stick':
        assert abs(got['xdd'] - s['wdd'] * sb) <= REL * scale
    if case.head == 'stick':
        assert abs(got['xdd'] * cb - got['ydd'] * sb) <= REL * scale
    if case.thread == 'stick' and case.head == 'stick':
        assert abs(got['ydd'] - s['wdd'] * cb) <= REL * scale


def test_the_cases_cover_every_karnopp_branch_flank_and_contact():
    """Each Karnopp case on both flanks; stick, both breakaways, both slide directions and
    open at the thread and at the head; each contact (upper, lower, head, base) open and
    closed somewhere."""
    seen = {(c.karnopp, c.flank) for c in CASES}
    for k in (1, 2, 3, 4):
        assert {(k, 'upper'), (k, 'lower')} <= seen, k
    dead = {'stick', 'break+', 'break-', 'open'}
    sliding = {'slide+', 'slide-', 'open'}
    assert {c.thread for c in CASES if c.karnopp in (1, 2)} >= dead
    assert {c.head for c in CASES if c.karnopp in (1, 3)} >= dead
    assert {c.thread for c in CASES if c.karnopp in (3, 4)} >= sliding
    assert {c.head for c in CASES if c.karnopp in (2, 4)} >= sliding
    assert {c.flank for c in CASES} == {'upper', 'lower', 'clearance'}
    assert {c.head_closed for c in CASES} == {True, False}
    assert {c.base_closed for c in CASES} == {True, False}
