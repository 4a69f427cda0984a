"""Equations of motion of the Basava-Hess single-bolt assembly (paper section 2).

Coordinates (all in m, velocities in m/s):

* ``x``: circumferential displacement of the bolt along the thread incline at
  the pitch radius (theta = x / r_p; positive x is loosening, it unloads the
  joint through eq 9);
* ``y``: bolt displacement normal to the thread incline;
* ``z``: axial displacement of the clamped component;
* ``w``: axial base motion, ``w = w_0 sin(omega t)`` for the sine excitation.

The state vector is ``s = (x, y, z, x', y', z')``. :func:`bolt_forces`
evaluates eqs 1-19 for one state; every choice that the transcription leaves
open is listed, with these function and constant names, in ``docs/model.md``.
"""

from numba import njit

# Indices of the packed parameter array (see BoltParameters.to_array).
P_M_B = 0
P_M_C = 1
P_K_H = 2
P_K_I = 3
P_K_T = 4
P_C_H = 5
P_C_I = 6
P_C_T = 7
P_MU_H = 8
P_MU_T_SLIP = 9
P_MU_HS = 10
P_MU_TS = 11
P_SIN_B = 12
P_COS_B = 13
P_D_O = 14
P_G = 15
P_V_MIN = 16
P_PRELOAD = 17
P_TWIST_GAIN = 18
P_FROZEN = 19
P_OMEGA = 20
P_W0 = 21
P_ACCEL = 22
P_INV_K_H = 23      #: 1 / k_h
P_INV_K_T = 24      #: 1 / k_t
P_INV_SIN_B = 25    #: 1 / sin(beta)
P_INV_M_B = 26      #: 1 / m_b
P_INV_M_C = 27      #: 1 / m_c
P_DELTA_I0 = 28     #: P / k_i
P_LOWER_FRICTION = 29  #: 1.0: the lower flank carries friction like the upper one; 0.0: none
N_PARAMS = 30

# Friction modes of an interface.
MODE_OPEN = 0     #: no contact (normal force zero)
MODE_STICK = 1    #: inside the Karnopp dead zone and below breakaway
MODE_SLIP = 2     #: sliding, or in the dead zone at the breakaway limit


@njit(cache=True)
def _contact(penetration, rate, stiffness, damping):
    """Normal force of one contact, eqs 4-6: N = pen (k + c pen'), zero when open, never < 0."""
    if penetration <= 0.0:
        return 0.0
    force = penetration * (stiffness + damping * rate)
    if force < 0.0:
        return 0.0
    return force


@njit(cache=True)
def _clip(value, limit):
    """Limit a stick friction force to +- limit (eqs 10, 11, 15, 18)."""
    if value > limit:
        return limit
    if value < -limit:
        return -limit
    return value


@njit(cache=True)
def _slip(velocity, limit):
    """Sliding friction opposing the slip velocity (eqs 14, 17)."""
    if velocity > 0.0:
        return -limit
    return limit


@njit(cache=True)
def bolt_forces(p, x, y, z, xd, yd, zd, w, wd, wdd):
    """Evaluate the model at one state.

    :param p: packed parameters (``BoltParameters.to_array()``).
    :param x, y, z: positions in m; ``xd, yd, zd`` velocities in m/s.
    :param w, wd, wdd: base displacement (m), velocity (m/s), acceleration (m/s^2).
    :returns: tuple ``(xdd, ydd, zdd, clamp_force, thread_normal_force,
        head_normal_force, base_normal_force, thread_friction_force,
        head_friction_force, thread_mode, head_mode, lower_flank, regime)``:
        accelerations in m/s^2; forces in N (thread normal force signed, positive
        on the upper flank, eq 6, negative on the lower flank); modes
        ``MODE_OPEN/STICK/SLIP``; ``lower_flank`` 1.0 while the lower flank touches;
        ``regime`` an int with one bit per switch of the model (dead zones,
        breakaway limits, slip directions, contacts): the right-hand side is
        smooth as long as it does not change.
    """
    m_b = p[P_M_B]
    m_c = p[P_M_C]
    k_h = p[P_K_H]
    k_i = p[P_K_I]
    k_t = p[P_K_T]
    g = p[P_G]
    sb = p[P_SIN_B]
    cb = p[P_COS_B]

    # Static deflections, eqs 9, 7, 8 (re-evaluated with the current x and w).
    if p[P_FROZEN] == 0.0:
        delta_i = p[P_DELTA_I0] - (x - w * sb) * p[P_TWIST_GAIN]
    else:
        delta_i = p[P_DELTA_I0]
    delta_h = (k_i * delta_i - m_c * g) * p[P_INV_K_H]
    delta_t = (k_h * delta_h - m_b * g) * p[P_INV_K_T] * cb

    # Normal forces, eqs 4-6, and the lower flank across the clearance d_o.
    head_normal = _contact(z + delta_h - y * cb - x * sb, zd - yd * cb - xd * sb, k_h, p[P_C_H])
    base_normal = _contact(w + delta_i - z, wd - zd, k_i, p[P_C_I])
    thread_pen = y + delta_t - w * cb
    thread_rate = yd - wd * cb
    upper = _contact(thread_pen, thread_rate, k_t, p[P_C_T])
    lower = _contact(-thread_pen - p[P_D_O], -thread_rate, k_t, p[P_C_T])
    thread_normal = upper - lower            # N_t, acting along -y on the bolt
    thread_abs = upper + lower * p[P_LOWER_FRICTION]   # |N_t| for the friction limits

    # Karnopp friction, eqs 10-19.
    v_min = p[P_V_MIN]
    thread_vel = xd - wd * sb                # thread sliding velocity
    head_vel = xd * cb - yd * sb             # head sliding velocity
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

    if thread_abs <= 0.0:
        thread_mode = MODE_OPEN
    elif thread_dead and -thread_limit < thread_stick_force < thread_limit:
        thread_mode = MODE_STICK
    else:
        thread_mode = MODE_SLIP
    if head_normal <= 0.0:
        head_mode = MODE_OPEN
    elif head_dead and -head_limit < head_stick_force < head_limit:
        head_mode = MODE_STICK
    else:
        head_mode = MODE_SLIP
    lower_flank = 1.0 if lower > 0.0 else 0.0
    # Which branch of every switch the state is on (bit set = first alternative):
    # dead zones, breakaway limits, slip directions, and each contact force positive.
    regime = ((1 if thread_dead else 0)
              | (2 if head_dead else 0)
              | (4 if thread_friction == thread_limit or thread_friction == -thread_limit
                 else 0)
              | (8 if head_friction == head_limit or head_friction == -head_limit else 0)
              | (16 if thread_vel > 0.0 else 0)
              | (32 if head_vel > 0.0 else 0)
              | (64 if upper > 0.0 else 0)
              | (128 if lower > 0.0 else 0)
              | (256 if head_normal > 0.0 else 0)
              | (512 if base_normal > 0.0 else 0))
    return (xdd, ydd, zdd, clamp_force, thread_normal, head_normal, base_normal,
            thread_friction, head_friction, thread_mode, head_mode, lower_flank, regime)
