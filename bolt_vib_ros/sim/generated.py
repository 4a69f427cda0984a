"""The shaker's generated modes (sweep, random, sine-on-random, shock) -> a tick's base motion.

A drop-in for :class:`~bolt_vib_ros.sim.input.InputFollower` as the run uses it: it never makes
a tick wait, a hold (pause, divergence) holds the base still and the sequence goes on from
there, ``restart`` gives the same sequence again. No ROS.
"""

import math

from bolt_vib_ros.core.excitation import expected_rms, generator, statistics_period
from bolt_vib_ros.core.generated_base import GeneratedBase


class GeneratedFollower(GeneratedBase):
    """Base motion from the excitation ``profile`` of the node's ``settings``, the base at
    rest at ``w_hold`` (m) until the first tick."""

    def __init__(self, settings, profile, w_hold=0.0):
        self.rate = settings.excitation_rate
        self.profile = profile
        super().__init__(generator(profile, self.rate), settings.input_highpass, w_hold)
        self.requested_period = settings.statistics_period
        #: Measured RMS (m/s^2) of the latest diagnostics window (``None``: none yet).
        self.window_rms = None

    #: Base displacement (m) and velocity (m/s) now.
    base_now = property(lambda self: (self.w, self.wd))

    def period(self):
        """The statistics window in s now (docs/excitation.md, "The statistics window")."""
        return statistics_period(self.profile, self.requested_period, self.gen.frequency)

    def steps(self, n_steps, sim_time, dt, quantum, now):
        """Base motion of a tick: ``(n_steps, base arrays, None)``; never fewer steps."""
        return n_steps, self.fill(sim_time, dt, n_steps), None

    def update(self, settings, profile):
        """Apply a change of the same mode and rate live (the generator's ``update``:
        phase continuous, docs/excitation.md "Live changes") and the high-pass."""
        if profile != self.profile:
            self.gen.update(profile)
            self.profile = profile
        self.requested_period = settings.statistics_period
        self.set_highpass(settings.input_highpass)

    def take_window(self):
        """Close the diagnostics window: its measured RMS (m/s^2 or ``None``) is kept."""
        self.window_rms = self.take_rms()

    def values(self):
        """What the diagnostics show of the excitation: ``{key: text}`` (frequency in Hz of the
        last sample, measured and profile RMS in m/s^2, statistics window in s)."""
        f, rms, period = self.gen.frequency, self.window_rms, self.period()
        return dict(excitation_frequency='n/a' if f is None else f'{f:.6g}',
                    base_accel_rms='n/a' if rms is None or not math.isfinite(rms)
                    else f'{rms:.6g}',
                    base_accel_rms_profile=f'{expected_rms(self.profile, period, f):.6g}',
                    statistics_period=f'{period:.6g}')
