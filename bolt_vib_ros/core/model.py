"""Equations of motion of the Basava-Hess single-bolt assembly (paper section 2).

Coordinates (m, m/s): ``x`` circumferential bolt displacement along the thread incline at the
pitch radius (theta = x / r_p; positive x loosens, unloading the joint through eq 9), ``y``
bolt displacement normal to the incline, ``z`` axial displacement of the clamped component,
``w`` axial base motion; the state is ``s = (x, y, z, x', y', z')``. :func:`bolt_forces`
evaluates eqs 1-19 at one state; the transcription's choices are listed in docs/model.md.
"""

from numba import njit

from bolt_vib_ros.core.layouts import AUX, PARAMETER

# Indices of the packed parameter array, from its one declaration (layouts.PARAMETER).
_P = PARAMETER
P_M_B, P_M_C, P_K_H, P_K_I, P_K_T = _P.m_b, _P.m_c, _P.k_h, _P.k_i, _P.k_t
P_C_H, P_C_I, P_C_T = _P.c_h, _P.c_i, _P.c_t
P_MU_H, P_MU_T_SLIP, P_MU_HS, P_MU_TS = _P.mu_h, _P.mu_t_slip, _P.mu_hs, _P.mu_ts
P_SIN_B, P_COS_B, P_D_O, P_G, P_V_MIN = _P.sin_beta, _P.cos_beta, _P.d_o, _P.g, _P.v_min
P_TWIST_GAIN, P_FROZEN, P_LOWER_FRICTION = _P.twist_gain, _P.frozen, _P.lower_friction
P_OMEGA, P_W0, P_ACCEL = _P.omega, _P.w0, _P.accel
P_INV_K_H, P_INV_K_T, P_INV_SIN_B = _P.inv_k_h, _P.inv_k_t, _P.inv_sin_beta
P_INV_M_B, P_INV_M_C, P_DELTA_I0 = _P.inv_m_b, _P.inv_m_c, _P.delta_i0

# Indices of the bolt_forces tuple, from its declaration (layouts.AUX).
A_XDD, A_YDD, A_ZDD, A_CLAMP = AUX.xdd, AUX.ydd, AUX.zdd, AUX.clamp_force
A_THREAD_N, A_HEAD_N, A_BASE_N = (AUX.thread_normal_force, AUX.head_normal_force,
                                  AUX.base_normal_force)
A_THREAD_F, A_HEAD_F = AUX.thread_friction_force, AUX.head_friction_force
A_THREAD_MODE, A_HEAD_MODE, A_LOWER, A_REGIME = (AUX.thread_mode, AUX.head_mode,
                                                  AUX.lower_flank, AUX.regime)

MODE_OPEN = 0     #: no contact (normal force zero)
MODE_STICK = 1    #: inside the Karnopp dead zone and below breakaway
MODE_SLIP = 2     #: sliding, or in the dead zone at the breakaway limit

# The switch regime: one bit per switch of the model (bit set = the first alternative). The
# right-hand side is a smooth function of the state as long as the regime does not change.
R_THREAD_DEAD = 1     #: thread slip velocity inside [-v_min, v_min] (eqs 10, 15)
R_HEAD_DEAD = 2       #: head slip velocity inside [-v_min, v_min] (eqs 11, 18)
R_THREAD_LIMIT = 4    #: thread friction at its limit (breakaway or sliding)
R_HEAD_LIMIT = 8      #: head friction at its limit
R_THREAD_ABOVE = 16   #: thread slip velocity above +v_min (slip direction of eq 17)
R_HEAD_ABOVE = 32     #: head slip velocity above +v_min (slip direction of eq 14)
R_UPPER = 64          #: upper thread flank pushes (eq 6 force > 0)
R_LOWER = 128         #: lower thread flank pushes
R_HEAD = 256          #: head contact pushes (eq 4)
R_BASE = 512          #: component-base contact pushes (eq 5)
#: Every regime bit (R_BASE is the highest).
ALL_BITS = 2 * R_BASE - 1


@njit(cache=True, inline='always')
def kinematics(p, x, y, z, xd, yd, zd, w, wd):
    """Deflections, penetrations and slip velocities at one state (eqs 4-9).

    :returns: ``(delta_i, thread_pen, thread_rate, head_pen, head_rate, base_pen,
        base_rate, thread_vel, head_vel)``: the component-base deflection of eq 9 (m); the
        upper-flank, head and base penetrations (m) and their printed rates (m/s, eqs 4-6);
        the thread and head sliding velocities (m/s, eqs 10-11).
    """
    sb = p[P_SIN_B]
    cb = p[P_COS_B]
    if p[P_FROZEN] == 0.0:
        delta_i = p[P_DELTA_I0] - (x - w * sb) * p[P_TWIST_GAIN]
    else:
        delta_i = p[P_DELTA_I0]
    delta_h = (p[P_K_I] * delta_i - p[P_M_C] * p[P_G]) * p[P_INV_K_H]
    delta_t = (p[P_K_H] * delta_h - p[P_M_B] * p[P_G]) * p[P_INV_K_T] * cb
    return (delta_i, y + delta_t - w * cb, yd - wd * cb,
            z + delta_h - y * cb - x * sb, zd - yd * cb - xd * sb,
            w + delta_i - z, wd - zd, xd - wd * sb, xd * cb - yd * sb)


@njit(cache=True, inline='always')
def _contact(penetration, rate, stiffness, damping):
    """Normal force of one contact, eqs 4-6: N = pen (k + c pen'), zero when open, never < 0."""
    if penetration <= 0.0:
        return 0.0
    force = penetration * (stiffness + damping * rate)
    if force < 0.0:
        return 0.0
    return force


@njit(cache=True, inline='always')
def _clip(value, limit):
    """Limit a stick friction force to +- limit (eqs 10, 11, 15, 18)."""
    if value > limit:
        return limit
    if value < -limit:
        return -limit
    return value


@njit(cache=True, inline='always')
def _slip(velocity, limit):
    """Sliding friction opposing the slip velocity (eqs 14, 17)."""
    if velocity > 0.0:
        return -limit
    return limit


@njit(cache=True, inline='always')
def _mode(normal, dead, stick_force, limit):
    """Friction mode (``MODE_*``) of one interface."""
    if normal <= 0.0:
        return MODE_OPEN
    if dead and -limit < stick_force < limit:
        return MODE_STICK
    return MODE_SLIP


@njit(cache=True, inline='always')
def bolt_forces(p, x, y, z, xd, yd, zd, w, wd, wdd):
    """Evaluate the model at one state.

    ``p``: ``BoltParameters.to_array()``; ``x, y, z`` positions in m, ``xd, yd, zd`` their
    velocities in m/s; ``w, wd, wdd`` the base (m, m/s, m/s^2).

    :returns: the tuple of ``layouts.AUX`` (index it with the ``A_*`` constants): the
        accelerations, forces, friction modes (``MODE_*``) and the switch ``regime``
        (``R_*`` bits: the right-hand side is smooth as long as it does not change).
    """
    m_b = p[P_M_B]
    k_h = p[P_K_H]
    k_i = p[P_K_I]
    k_t = p[P_K_T]
    g = p[P_G]
    sb = p[P_SIN_B]
    cb = p[P_COS_B]

    # Static deflections (eqs 9, 7, 8, re-evaluated with the current x and w), penetrations
    # and slip velocities: the arguments of every switch of the model.
    (delta_i, thread_pen, thread_rate, head_pen, head_rate, base_pen, base_rate, thread_vel,
     head_vel) = kinematics(p, x, y, z, xd, yd, zd, w, wd)

    # Normal forces, eqs 4-6, and the lower flank across the clearance d_o.
    head_normal = _contact(head_pen, head_rate, k_h, p[P_C_H])
    base_normal = _contact(base_pen, base_rate, k_i, p[P_C_I])
    upper = _contact(thread_pen, thread_rate, k_t, p[P_C_T])
    lower = _contact(-thread_pen - p[P_D_O], -thread_rate, k_t, p[P_C_T])
    thread_normal = upper - lower            # N_t, acting along -y on the bolt
    thread_abs = upper + lower * p[P_LOWER_FRICTION]   # |N_t| for the friction limits

    # Karnopp friction, eqs 10-19.
    v_min = p[P_V_MIN]
    thread_dead = -v_min <= thread_vel <= v_min
    head_dead = -v_min <= head_vel <= v_min
    thread_limit = p[P_MU_TS] * thread_abs
    head_limit = p[P_MU_HS] * head_normal
    thread_stick_force = 0.0
    head_stick_force = 0.0
    if thread_dead and head_dead:
        # Case 1, both stick: eqs 10-13.
        thread_stick_force = ((m_b * wdd - head_normal + thread_normal * cb + m_b * g)
                              * p[P_INV_SIN_B])
        thread_friction = _clip(thread_stick_force, thread_limit)
        head_stick_force = -thread_stick_force * cb - thread_normal * sb
        head_friction = _clip(head_stick_force, head_limit)
    elif thread_dead:
        # Case 2, only the threads stick: eqs 14-16.
        head_friction = _slip(head_vel, p[P_MU_H] * head_normal)
        thread_stick_force = (m_b * wdd * sb - head_normal * sb - head_friction * cb
                              + m_b * g * sb)
        thread_friction = _clip(thread_stick_force, thread_limit)
    elif head_dead:
        # Case 3, only the head sticks: eqs 17-19.
        thread_friction = _slip(thread_vel, p[P_MU_T_SLIP] * thread_abs)
        head_stick_force = -thread_friction * cb - thread_normal * sb
        head_friction = _clip(head_stick_force, head_limit)
    else:
        # Case 4, both slip: eqs 14 and 17.
        head_friction = _slip(head_vel, p[P_MU_H] * head_normal)
        thread_friction = _slip(thread_vel, p[P_MU_T_SLIP] * thread_abs)

    # Equations of motion, eqs 1-3.
    inv_m_b = p[P_INV_M_B]
    ydd = (-thread_normal + head_normal * cb - head_friction * sb) * inv_m_b - g * cb
    xdd = (thread_friction + head_normal * sb + head_friction * cb) * inv_m_b - g * sb
    zdd = (-head_normal + base_normal) * p[P_INV_M_C] - g

    # Clamp force F_c = k_i delta_i (paper), or the spring part of N_i (frozen).
    if p[P_FROZEN] == 0.0:
        clamp_force = k_i * delta_i
    else:
        clamp_force = k_i * (w + delta_i - z)

    thread_mode = _mode(thread_abs, thread_dead, thread_stick_force, thread_limit)
    head_mode = _mode(head_normal, head_dead, head_stick_force, head_limit)
    lower_flank = 1.0 if lower > 0.0 else 0.0
    # Which branch of every switch the state is on (R_* bits). The slip direction is a
    # switch only outside the dead zone (inside it the force does not depend on the sign).
    regime = ((R_THREAD_DEAD if thread_dead else 0)
              | (R_HEAD_DEAD if head_dead else 0)
              | (R_THREAD_LIMIT if thread_friction == thread_limit
                 or thread_friction == -thread_limit else 0)
              | (R_HEAD_LIMIT if head_friction == head_limit or head_friction == -head_limit
                 else 0)
              | (R_THREAD_ABOVE if thread_vel > v_min else 0)
              | (R_HEAD_ABOVE if head_vel > v_min else 0)
              | (R_UPPER if upper > 0.0 else 0)
              | (R_LOWER if lower > 0.0 else 0)
              | (R_HEAD if head_normal > 0.0 else 0)
              | (R_BASE if base_normal > 0.0 else 0))
    return (xdd, ydd, zdd, clamp_force, thread_normal, head_normal, base_normal,
            thread_friction, head_friction, thread_mode, head_mode, lower_flank, regime)
