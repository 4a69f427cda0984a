"""A node's parameter values as one immutable object, and the log line of a change.
No rclpy: a product's ROS-free logic, such as the monitor's core, reads the same object."""

from bolt_vib_ros.core.parameters import ParameterError


def change_text(old, new, names):
    """The log line of a change: ``parameters changed: name old -> new, ...`` (sorted)."""
    return 'parameters changed: ' + ', '.join(
        f'{n} {getattr(old, n)!r} -> {getattr(new, n)!r}' for n in sorted(names))


class Settings:
    """A node's parameter values, read as attributes, immutable; a subclass sets :attr:`specs`
    (its table) and may override :meth:`check`. Values not given are the defaults."""

    #: The table: :class:`~bolt_vib_ros.core.parameters.ParameterSpec` rows, in order.
    specs = ()

    def __init__(self, values=(), **changes):
        given = {**dict(values), **changes}
        unknown = set(given) - {s.name for s in self.specs}
        if unknown:
            raise TypeError(f'{type(self).__name__}: no parameter {sorted(unknown)}')
        object.__setattr__(self, '_values', {s.name: given.get(s.name, s.default)
                                             for s in self.specs})

    def __getattr__(self, name):
        try:
            return self.__dict__['_values'][name]
        except KeyError:
            raise AttributeError(name) from None

    def __setattr__(self, name, value):
        raise AttributeError(f'{type(self).__name__} is read-only: use replace()')

    def __eq__(self, other):
        return type(other) is type(self) and other._values == self._values

    def __repr__(self):
        return f'{type(self).__name__}({self._values!r})'

    def as_dict(self):
        """``{name: value}`` in table order (a copy)."""
        return dict(self._values)

    def replace(self, **changes):
        """A copy with ``changes`` (not validated: see :meth:`validated`)."""
        return type(self)(self._values, **changes)

    def check(self):
        """Raise :class:`ParameterError` for a combination of values that is not allowed."""

    @classmethod
    def validated(cls, values):
        """Settings of a complete ``{name: value}`` set: each row, then :meth:`check`;
        ParameterError naming the first offending parameter."""
        for spec in cls.specs:
            reason = spec.check(values[spec.name])
            if reason is not None:
                raise ParameterError(reason)
        settings = cls(values)
        settings.check()
        return settings

    @classmethod
    def help_lines(cls):
        """One ``--help`` line per row: name, default, allowed range, description."""
        return [f'  {s.name} = {s.default!r}: {s.range_text()}'
                f"{'' if s.runtime else ' (read-only while running)'}; {s.description}"
                f"{f' [{s.unit}]' if s.unit else ''}" for s in cls.specs]
