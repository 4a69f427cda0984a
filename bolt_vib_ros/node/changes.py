"""What an accepted parameter change does to the running sim_node, as data.

No ROS: a :class:`Change` holds the values before and after and says which effects are
due (docs/node.md, "Parameters", Effects); the node's post-set callback applies them in
order (model, input follower, base, decimation, pacing, timers, ``/clock`` grid) and logs
:meth:`Change.log_line`.
"""

from dataclasses import dataclass

from bolt_vib_ros.core.parameters import MODEL_PARAMETER_NAMES
from bolt_vib_ros.node.parameter_bridge import change_text

#: The parameters behind each effect.
REBUILDS_MODEL = frozenset(MODEL_PARAMETER_NAMES) | {'dt'}
REDECIMATES = frozenset({'dt', 'publish_rate'})
REANCHORS = frozenset({'real_time_factor'})
REMAKES_TIMERS = frozenset({'diagnostics_rate', 'status_period'})
REGRIDS_CLOCK = frozenset({'clock_rate', 'publish_clock'})
#: Appended to the log line when ``initial_motion`` changes without taking effect.
INITIAL_MOTION_NOTE = ' (initial_motion applies from the next ~/reset or preload change)'


@dataclass(frozen=True)
class Change:
    """An accepted change: ``old`` and ``new`` ``{name: value}``, ``names`` that differ."""

    old: dict
    new: dict
    names: frozenset

    def _any(self, names):
        return bool(self.names & names)

    @property
    def model(self):
        """The simulator takes new model parameters or a new step."""
        return self._any(REBUILDS_MODEL)

    @property
    def input(self):
        """``'start'`` or ``'stop'`` the base_accel follower, or ``None`` (no switch)."""
        if 'excitation' not in self.names:
            return None
        return 'start' if self.new['excitation'] == 'topic' else 'stop'

    @property
    def decimation(self):
        """Steps per published sample change."""
        return self._any(REDECIMATES)

    @property
    def reanchor(self):
        """The pacing restarts from now (a new target factor)."""
        return self._any(REANCHORS)

    @property
    def timers(self):
        """The diagnostics and status timers are made anew."""
        return self._any(REMAKES_TIMERS)

    @property
    def clock(self):
        """The ``/clock`` grid takes the (new) rate from the current time."""
        return self._any(REGRIDS_CLOCK)

    def log_line(self, diverged=False):
        """The log line of the change (``diverged``: the node is diverged, so the change
        restarts it and ``initial_motion`` applies now)."""
        note = ''
        if 'initial_motion' in self.names and not ('preload' in self.names or diverged):
            note = INITIAL_MOTION_NOTE
        return change_text(self.old, self.new, self.names) + note
