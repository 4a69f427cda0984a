"""What an accepted parameter change does to the running sim_node, as data.

No ROS: a :class:`Change` holds the values before and after and says which effects are
due (docs/node.md, "Parameters", Effects); the node's post-set callback applies them in
order (model, input follower, base, decimation, pacing, timers, ``/clock`` grid) and logs
:meth:`Change.log_line`. :func:`change_text` is the log line of the other nodes' changes.
"""

from dataclasses import dataclass

from bolt_vib_ros.core.parameters import MODEL_PARAMETER_NAMES

#: What a change does to the running node, by effect: the parameters that cause it.
EFFECTS = {
    'model': frozenset(MODEL_PARAMETER_NAMES) | {'dt'},   # new model parameters or step
    'decimation': frozenset({'dt', 'publish_rate'}),      # steps per published sample
    'reanchor': frozenset({'real_time_factor'}),          # the pacing restarts from now
    'timers': frozenset({'diagnostics_rate', 'status_period'}),   # made anew
    'clock': frozenset({'clock_rate', 'publish_clock'}),  # /clock grid from the current time
    'release': frozenset({'release_period'}),             # the release thread's wake-ups
}
#: Appended to the log line when ``initial_motion`` changes without taking effect.
INITIAL_MOTION_NOTE = ' (initial_motion applies from the next ~/reset or preload change)'


def change_text(old, new, names):
    """The log line of a change, any node's: ``parameters changed: name old -> new, ...``
    (``names`` sorted)."""
    return 'parameters changed: ' + ', '.join(
        f'{n} {old[n]!r} -> {new[n]!r}' for n in sorted(names))


@dataclass(frozen=True)
class Change:
    """An accepted change: ``old`` and ``new`` ``{name: value}``, ``names`` that differ."""

    old: dict
    new: dict
    names: frozenset

    def does(self, effect):
        """Whether the change has ``effect`` (a key of :data:`EFFECTS`)."""
        return bool(self.names & EFFECTS[effect])

    @property
    def input(self):
        """``'start'`` or ``'stop'`` the base_accel follower, or ``None`` (no switch)."""
        if 'excitation' not in self.names:
            return None
        return 'start' if self.new['excitation'] == 'topic' else 'stop'

    def log_line(self, diverged=False):
        """The log line of the change (``diverged``: the node is diverged, so the change
        restarts it and ``initial_motion`` applies now)."""
        note = ''
        if 'initial_motion' in self.names and not ('preload' in self.names or diverged):
            note = INITIAL_MOTION_NOTE
        return change_text(self.old, self.new, self.names) + note
