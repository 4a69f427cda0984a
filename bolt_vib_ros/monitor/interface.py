"""bolt_monitor's interface as data: its parameter table (each row written once) and the
settings that read their defaults from it."""

from bolt_vib_ros.core.parameters import ParameterError, ParameterSpec
from bolt_vib_ros.ros.settings import Settings

#: Force/torque components of a geometry_msgs/Wrench the clamp force may be read from.
COMPONENTS = ('force.x', 'force.y', 'force.z', 'torque.x', 'torque.y', 'torque.z')
#: Complete windows kept (for the trend and the summary); the trend uses the last few.
HISTORY = 1000


def _spec(*args, **kwargs):
    return ParameterSpec(*args, group='monitor', **kwargs)


#: The monitor node's parameters: name, default, unit, description, range (one table).
MONITOR_PARAMETER_TABLE = (
    _spec('topic', 'clamp_force', '', 'geometry_msgs/WrenchStamped topic to watch (relative '
          'names follow the node namespace); a change restarts the monitor'),
    _spec('component', 'force.z', '', 'wrench component that is the clamp force; a change '
          'restarts the monitor', choices=COMPONENTS),
    _spec('window', 0.5, 's', 'length of one averaging window in stamp time', 0.001, 3600.0),
    _spec('trend_windows', 10, '', 'number of latest complete windows in the least-squares '
          'trend', 3, HISTORY),
    _spec('reference', 0.0, 'N', 'reference clamp force; 0 takes the mean of the first '
          'settled window (see settle_time)', 0.0, 1.0e7),
    _spec('settle_time', 0.5, 's', 'stamp time after the first sample before the window '
          'that becomes the reference may start (skips the start-up transient)', 0.0, 1.0e5),
    _spec('warn_loss_pct', 10.0, '%', 'loss of clamp force against the reference that '
          'raises WARN', 0.0, 100.0, low_open=True),
    _spec('error_loss_pct', 30.0, '%', 'loss of clamp force against the reference that '
          'raises ERROR; also the alarm threshold of time_to_alarm', 0.0, 100.0, low_open=True),
    _spec('tighten_warn_pct', 20.0, '%', 'gain of clamp force against the reference that '
          'raises WARN (vibration can tighten a joint, paper Table 1)', 0.0, 1000.0,
          low_open=True),
    _spec('hysteresis', 1.0, '%', 'dead band of the three thresholds above, in % of the '
          'reference: a level raised at a threshold is left only once the change is back '
          'past it by this margin (WARN at -10 % is left above -9 %); 0 disables; below '
          'warn_loss_pct and tighten_warn_pct', 0.0, 100.0),
    _spec('horizon', 60.0, 's', 'WARN when a significant loosening trend reaches the alarm '
          'threshold within this time (stamp time); 0 disables', 0.0, 1.0e7),
    _spec('trend_sigma', 2.0, '', 'standard errors by which the trend must be below 0 to '
          'count as loosening for the horizon warning', 0.0, 100.0),
    _spec('max_gap', 0.1, 's', 'stamp gap between consecutive samples counted as a gap (and '
          'a WARN)', 0.0, 3600.0, low_open=True),
    _spec('stale_timeout', 2.0, 's', 'wall time without any sample after which the status '
          'is STALE', 0.01, 3600.0),
    _spec('diagnostics_rate', 1.0, 'Hz', 'rate (wall time) of /diagnostics; a level change '
          'is published at once', 0.1, 100.0),
)


class MonitorSettings(Settings):
    """Validated monitor settings: one attribute per row of :data:`MONITOR_PARAMETER_TABLE`
    (the defaults are the table's)."""

    specs = MONITOR_PARAMETER_TABLE

    def check(self):
        if not self.topic.strip():
            raise ParameterError('topic must not be empty')
        for name in ('warn_loss_pct', 'tighten_warn_pct'):
            if self.hysteresis >= getattr(self, name):
                raise ParameterError(
                    f'hysteresis ({self.hysteresis:g} %) must be below {name} '
                    f'({getattr(self, name):g} %): the level could not return to OK')
        if self.warn_loss_pct >= self.error_loss_pct:
            raise ParameterError(
                f'warn_loss_pct ({self.warn_loss_pct:g} %) must be below error_loss_pct '
                f'({self.error_loss_pct:g} %)')
