"""Compatibility names for code outside the core that still indexes by constant.

sim_node.py, study.py and the node tests predate core/layouts.py and index samples, cycles
and counters as ``integrator.S_CLAMP`` etc. These are the same integers as the layouts'
(``SAMPLE.clamp_force``); new code uses the layouts by name. The integration itself lives
in :mod:`.stepper` (the Runge-Kutta step), :mod:`.methods` (fixed, hybrid, adaptive) and
:mod:`.recorder` (the bookkeeping). Remove this module once nothing imports it.
"""

from bolt_vib_ros.core.layouts import COUNTER, CYCLE, SAMPLE

S_T = SAMPLE.t
S_CLAMP = SAMPLE.clamp_force
S_X = SAMPLE.x
S_XD = SAMPLE.x_dot
S_THREAD_N = SAMPLE.thread_normal_force
S_HEAD_N = SAMPLE.head_normal_force
S_BASE_N = SAMPLE.base_normal_force
S_THREAD_MODE = SAMPLE.thread_mode
S_HEAD_MODE = SAMPLE.head_mode
Y_MEAN_CLAMP = CYCLE.mean_clamp_force
K_STEPS = COUNTER.steps
K_CONTACT_THREAD = COUNTER.contact_thread
K_CONTACT_HEAD = COUNTER.contact_head
K_CONTACT_BASE = COUNTER.contact_base
K_STICK_THREAD = COUNTER.stick_thread
K_SLIP_THREAD = COUNTER.slip_thread
K_STICK_HEAD = COUNTER.stick_head
K_SLIP_HEAD = COUNTER.slip_head
K_LOWER_FLANK = COUNTER.lower_flank
K_SEPARATIONS_THREAD = COUNTER.separations_thread
K_SEPARATIONS_HEAD = COUNTER.separations_head
K_SEPARATIONS_BASE = COUNTER.separations_base
K_TRANSITIONS_THREAD = COUNTER.transitions_thread
K_TRANSITIONS_HEAD = COUNTER.transitions_head
