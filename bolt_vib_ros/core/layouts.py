"""Array layouts of the core, each declared once: samples, per-cycle rows and running counters.

A :class:`Layout` is an ordered tuple of :class:`Field` (name, unit, description). Everything
else is derived from it: the column index (``SAMPLE.clamp_force`` is an ``int``), CSV headers
(``SAMPLE.names``), the docs' tables (:meth:`Layout.markdown`) and the diagnostics keys. The
jitted kernels cannot read attributes of Python objects, so they use module-level integer
constants; those are assigned from these layouts (``S_CLAMP = SAMPLE.clamp_force``), never
written as literals.

Units are SI; ``1`` marks a dimensionless value, ``steps`` a count of integration steps (the
fixed-grid steps of ``dt``; the weights are fractional where a method steps a fraction of a
grid step).
"""

from typing import NamedTuple


class Field(NamedTuple):
    """One column of a layout."""

    name: str
    unit: str
    description: str


class Layout:
    """An ordered, named set of array columns.

    :param title: what one row is, for docs and errors.
    :param fields: the columns, in array order.
    """

    def __init__(self, title, fields):
        self.title = title
        self.fields = tuple(Field(*f) for f in fields)
        self._index = {f.name: i for i, f in enumerate(self.fields)}
        if len(self._index) != len(self.fields):
            raise ValueError(f'{title}: duplicate column names')

    def __len__(self):
        return len(self.fields)

    def __iter__(self):
        return iter(self.fields)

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

    @property
    def units(self):
        return tuple(f.unit for f in self.fields)

    def row_dict(self, row):
        """``{name: float(value)}`` of one row."""
        return {f.name: float(row[i]) for i, f in enumerate(self.fields)}

    def markdown(self):
        """A Markdown table of the columns (the docs' tables are checked against this)."""
        lines = ['| column | unit | description |', '|---|---|---|']
        lines += [f'| `{f.name}` | {f.unit} | {f.description} |' for f in self.fields]
        return '\n'.join(lines)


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
    ('contact_thread', '1', 'fraction of the period with thread contact'),
    ('contact_head', '1', 'fraction of the period with head contact'),
    ('contact_base', '1', 'fraction of the period with component-base contact'),
    ('stick_thread', '1', 'fraction of the period the thread sticks'),
    ('slip_thread', '1', 'fraction of the period the thread slips'),
    ('stick_head', '1', 'fraction of the period the head sticks'),
    ('slip_head', '1', 'fraction of the period the head slips'),
])

#: Running totals since the last reset (read by the node's diagnostics and the bench).
COUNTER = Layout('counter', [
    ('decim', 'steps', 'steps since the last sample (decimation phase)'),
    ('steps', 'steps', 'integration steps taken'),
    ('contact_thread', 'steps', 'steps with thread contact'),
    ('contact_head', 'steps', 'steps with head contact'),
    ('contact_base', 'steps', 'steps with component-base contact'),
    ('stick_thread', 'steps', 'steps the thread sticks'),
    ('slip_thread', 'steps', 'steps the thread slips'),
    ('stick_head', 'steps', 'steps the head sticks'),
    ('slip_head', 'steps', 'steps the head slips'),
    ('lower_flank', 'steps', 'steps on the lower thread flank'),
    ('separations_thread', '1', 'thread contacts opening'),
    ('separations_head', '1', 'head contacts opening'),
    ('separations_base', '1', 'component-base contacts opening'),
    ('transitions_thread', '1', 'thread stick <-> slip changes'),
    ('transitions_head', '1', 'head stick <-> slip changes'),
    ('prev_thread', '1', 'thread mode at the previous step (bookkeeping)'),
    ('prev_head', '1', 'head mode at the previous step (bookkeeping)'),
    ('prev_base', '1', '1 while the component touched the base at the previous step'),
])
