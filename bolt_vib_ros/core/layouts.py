"""The core's array layouts, each declared once: state, samples, cycles, counters, parameters.

A :class:`Layout` is an ordered tuple of :class:`Field` (name, unit, description): column
indices (``SAMPLE.clamp_force`` is an ``int``), CSV headers (``SAMPLE.names``) and the docs'
tables (:meth:`Layout.markdown`) derive from it. Jitted kernels cannot read attributes, so
they use module constants assigned from these layouts, never literals. Units are SI; ``1``
marks a dimensionless value, ``steps`` a count of grid steps of ``dt``.
"""

from typing import NamedTuple


class Field(NamedTuple):
    """One column of a layout."""

    name: str
    unit: str
    description: str


class Layout:
    """An ordered, named set of array columns; ``title`` says what one row is."""

    def __init__(self, title, fields):
        self.title = title
        self.fields = tuple(Field(*f) for f in fields)
        self._index = {f.name: i for i, f in enumerate(self.fields)}
        if len(self._index) != len(self.fields):
            raise ValueError(f'{title}: duplicate column names')

    def __len__(self):
        return len(self.fields)

    def __getattr__(self, name):
        try:
            return self.__dict__['_index'][name]
        except KeyError:
            raise AttributeError(f'{self.__dict__.get("title", "layout")} has no column '
                                 f'{name!r}') from None

    def index(self, name):
        """Column index of ``name`` (raises ``KeyError`` naming the layout)."""
        try:
            return self._index[name]
        except KeyError:
            raise KeyError(f'{self.title} has no column {name!r}') from None

    @property
    def names(self):
        """Column names in array order (the CSV header)."""
        return tuple(f.name for f in self.fields)

    def markdown(self):
        """A Markdown table of the columns, in the form of docs/model.md's layout tables."""
        lines = ['| column | unit | description |', '|---|---|---|']
        lines += [f'| `{f.name}` | {f.unit} | {f.description} |' for f in self.fields]
        return '\n'.join(lines)


#: What the step counters count: (name, what), under one name in COUNTER and ACCUMULATOR
#: (steps) and in CYCLE (fractions of the period).
COUNTED = (('contact_thread', 'with thread contact'), ('contact_head', 'with head contact'),
           ('contact_base', 'with component-base contact'), ('stick_thread', 'the thread sticks'),
           ('slip_thread', 'the thread slips'), ('stick_head', 'the head sticks'),
           ('slip_head', 'the head slips'))
_STEP_COUNTS = [(name, 'steps', 'steps ' + what) for name, what in COUNTED]

#: One decimated sample of the integration (one row per ``decimation`` steps).
SAMPLE = Layout('sample', [
    ('t', 's', 'simulated time of the sample'),
    ('clamp_force', 'N', 'clamp force F_c = k_i delta_i (eq 9)'),
    ('x', 'm', 'circumferential bolt displacement at the pitch radius; positive = loosening'),
    ('x_dot', 'm/s', 'circumferential bolt velocity'),
    ('y', 'm', 'bolt displacement normal to the thread incline'),
    ('z', 'm', 'axial displacement of the clamped component'),
    ('w', 'm', 'axial base displacement'),
    ('thread_normal_force', 'N', 'thread normal force N_t (negative on the lower flank)'),
    ('head_normal_force', 'N', 'head normal force N_h'),
    ('base_normal_force', 'N', 'component-base normal force'),
    ('thread_friction_force', 'N', 'thread friction force F_t'),
    ('head_friction_force', 'N', 'head friction force F_h'),
    ('thread_mode', '1', 'thread friction mode: 0 open, 1 stick, 2 slip'),
    ('head_mode', '1', 'head friction mode: 0 open, 1 stick, 2 slip'),
])

#: One completed excitation period (statistics of the cycle).
CYCLE = Layout('cycle', [
    ('cycle', '1', 'index of the excitation period since the run start'),
    ('t_end', 's', 'simulated time at the end of the period'),
    ('mean_clamp_force', 'N', 'mean clamp force over the period'),
    ('min_clamp_force', 'N', 'smallest clamp force in the period'),
    ('max_clamp_force', 'N', 'largest clamp force in the period'),
    ('end_clamp_force', 'N', 'clamp force at the end of the period'),
    ('mean_x', 'm', 'mean circumferential displacement over the period'),
    ('min_thread_normal_force', 'N', 'smallest thread normal force in the period'),
    ('min_head_normal_force', 'N', 'smallest head normal force in the period'),
    ('min_base_normal_force', 'N', 'smallest component-base normal force in the period'),
    *[(name, '1', 'fraction of the period ' + what) for name, what in COUNTED],
])

#: Running totals since the last reset (read by the node's diagnostics and the bench).
COUNTER = Layout('counter', [
    ('decim', 'steps', 'steps since the last sample (decimation phase)'),
    ('steps', 'steps', 'integration steps taken'),
    *_STEP_COUNTS,
    ('lower_flank', 'steps', 'steps on the lower thread flank'),
    ('separations_thread', '1', 'thread contacts opening'),
    ('separations_head', '1', 'head contacts opening'),
    ('separations_base', '1', 'component-base contacts opening'),
    ('transitions_thread', '1', 'thread stick <-> slip changes'),
    ('transitions_head', '1', 'head stick <-> slip changes'),
    ('prev_thread', '1', 'thread mode at the previous step (bookkeeping)'),
    ('prev_head', '1', 'head mode at the previous step (bookkeeping)'),
    ('prev_base', '1', '1 while the component touched the base at the previous step'),
    ('accepted', '1', 'integration steps kept, of any size (coarse or plain)'),
    ('coarse_accepted', '1', 'hybrid: coarse steps kept (no switch inside)'),
    ('coarse_rejected', '1', 'hybrid: coarse steps discarded because a stage changed regime'),
    ('coarse_rejected_between', '1', 'hybrid: coarse steps discarded because a switching '
     'function crossed zero and back between the stages (stages all in one regime)'),
])

#: The integrator's state vector (``Simulator.state``): the model state, then what a chunked
#: run carries from call to call to be bitwise one call.
STATE = Layout('state', [
    ('x', 'm', 'circumferential bolt displacement at the pitch radius'),
    ('y', 'm', 'bolt displacement normal to the thread incline'),
    ('z', 'm', 'axial displacement of the clamped component'),
    ('x_dot', 'm/s', 'velocity of x'),
    ('y_dot', 'm/s', 'velocity of y'),
    ('z_dot', 'm/s', 'velocity of z'),
    ('t', 's', 'simulated time'),
    ('cycle_t0', 's', 'start time of the open statistics cycle'),
    ('sin', '1', 'sin(omega t), carried from step to step'),
    ('cos', '1', 'cos(omega t)'),
    ('k1_x', 'm/s', 'derivative of x at the current state (first-same-as-last stage)'),
    ('k1_y', 'm/s', 'derivative of y'),
    ('k1_z', 'm/s', 'derivative of z'),
    ('k1_x_dot', 'm/s^2', 'derivative of x_dot'),
    ('k1_y_dot', 'm/s^2', 'derivative of y_dot'),
    ('k1_z_dot', 'm/s^2', 'derivative of z_dot'),
    ('k1_valid', '1', '1 while sin, cos, k1_* and regime belong to the current state; set 0 '
     'after changing the state or the parameters from outside'),
    ('t_origin', 's', 'time of grid step 0 (t = t_origin + step_index dt, no drift)'),
    ('step_index', 'steps', 'grid steps since t_origin'),
    ('regime', '1', 'switch regime of the model at the current state (model.regime bits)'),
])

#: Accumulators of the open statistics cycle (weights in grid steps).
ACCUMULATOR = Layout('cycle accumulator', [
    ('n', 'steps', 'grid steps booked in the open cycle'),
    ('sum_clamp', 'N steps', 'weighted sum of the clamp force'),
    ('min_clamp', 'N', 'smallest clamp force'),
    ('max_clamp', 'N', 'largest clamp force'),
    ('sum_x', 'm steps', 'weighted sum of x'),
    ('min_thread_n', 'N', 'smallest magnitude of the thread normal force'),
    ('min_head_n', 'N', 'smallest head normal force'),
    ('min_base_n', 'N', 'smallest component-base normal force'),
    *_STEP_COUNTS,
    ('cycle_index', '1', 'index of the open cycle'),
])

#: The packed parameter array read by the kernels (``BoltParameters.to_array``).
PARAMETER = Layout('packed parameter', [
    ('m_b', 'kg', 'bolt mass'),
    ('m_c', 'kg', 'clamped component mass'),
    ('k_h', 'N/m', 'head contact stiffness'),
    ('k_i', 'N/m', 'component-base contact stiffness'),
    ('k_t', 'N/m', 'thread contact stiffness'),
    ('c_h', 'N s/m^2', 'head contact damping'),
    ('c_i', 'N s/m^2', 'component-base contact damping'),
    ('c_t', 'N s/m^2', 'thread contact damping'),
    ('mu_h', '1', 'head sliding friction coefficient (eq 14)'),
    ('mu_t_slip', '1', 'thread sliding coefficient of eq 17 (mu_t or mu_ts, '
     'thread_slip_coefficient)'),
    ('mu_hs', '1', 'head static friction coefficient'),
    ('mu_ts', '1', 'thread static friction coefficient'),
    ('sin_beta', '1', 'sin of the lead angle'),
    ('cos_beta', '1', 'cos of the lead angle'),
    ('d_o', 'm', 'thread clearance without pre-load'),
    ('g', 'm/s^2', 'gravity'),
    ('v_min', 'm/s', 'Karnopp dead-zone half width'),
    ('twist_gain', '1', 'sin(beta) / (1 + k_i/k_h + k_i/k_t), eq 9'),
    ('frozen', '1', "1.0 for deflection_model 'frozen', 0.0 for 'paper'"),
    ('omega', 'rad/s', 'excitation angular frequency'),
    ('w0', 'm', 'base displacement amplitude A / omega^2'),
    ('accel', 'm/s^2', 'base acceleration amplitude A'),
    ('inv_k_h', 'm/N', '1 / k_h'),
    ('inv_k_t', 'm/N', '1 / k_t'),
    ('inv_sin_beta', '1', '1 / sin(beta)'),
    ('inv_m_b', '1/kg', '1 / m_b'),
    ('inv_m_c', '1/kg', '1 / m_c'),
    ('delta_i0', 'm', 'P / k_i, the component-base deflection at rest (eq 9)'),
    ('lower_friction', '1', '1.0: the lower flank carries friction like the upper one'),
])

#: The tuple :func:`.model.bolt_forces` returns (indexed by the ``A_*`` of :mod:`.model`).
AUX = Layout('model output', [
    ('xdd', 'm/s^2', 'acceleration of x (eqs 1-3)'),
    ('ydd', 'm/s^2', 'acceleration of y (eqs 1-3)'),
    ('zdd', 'm/s^2', 'acceleration of z (eqs 1-3)'),
    ('clamp_force', 'N', 'clamp force F_c = k_i delta_i (eq 9)'),
    ('thread_normal_force', 'N', 'thread normal force N_t (eq 6; negative on the lower flank)'),
    ('head_normal_force', 'N', 'head normal force N_h (eq 4)'),
    ('base_normal_force', 'N', 'component-base normal force (eq 5)'),
    ('thread_friction_force', 'N', 'thread friction force F_t (eqs 10-19)'),
    ('head_friction_force', 'N', 'head friction force F_h (eqs 10-19)'),
    ('thread_mode', '1', 'thread friction mode: 0 open, 1 stick, 2 slip'),
    ('head_mode', '1', 'head friction mode: 0 open, 1 stick, 2 slip'),
    ('lower_flank', '1', '1.0 while the lower thread flank touches'),
    ('regime', '1', 'switch regime: one bit per switch of the model (model.R_*)'),
])

#: Every layout, by the key used in the docs' markers (``<!-- layout: state -->``).
LAYOUTS = {'state': STATE, 'sample': SAMPLE, 'cycle': CYCLE, 'counter': COUNTER,
           'accumulator': ACCUMULATOR, 'parameter': PARAMETER, 'aux': AUX}
