"""The shaker's generated modes (sweep, random, sine-on-random, shock) -> a tick's base motion.

A drop-in for the topic mode's :class:`~bolt_vib_ros.sim.input.InputFollower` as the run
uses it (``steps``, ``end_segment``, ``base_now``, ``live``, ``update``), built on
:class:`~bolt_vib_ros.core.generated_base.GeneratedBase`: a generator never makes a tick
wait, a hold (pause, divergence) holds the base still and the sequence goes on from there,
``restart`` gives the same sequence again. No ROS.
"""

import math

from bolt_vib_ros.core.excitation import expected_rms, generator, statistics_period
from bolt_vib_ros.core.generated_base import GeneratedBase


class GeneratedFollower:
    """Base motion from the excitation ``profile`` of the node's ``settings``, the base at
    rest at ``w_hold`` (m) until the first tick."""

    def __init__(self, settings, profile, w_hold=0.0):
        self.rate = settings.excitation_rate
        self.profile = profile
        self.gen = generator(profile, self.rate)
        self.base = GeneratedBase(self.gen, settings.input_highpass, w_hold)
        self.requested_period = settings.statistics_period
        #: Measured RMS (m/s^2) of the latest diagnostics window (``None``: none yet).
        self.window_rms = None

    @property
    def live(self):
        """Whether the base is moving (a fill since the last hold)."""
        return self.base.base.live

    @property
    def base_now(self):
        """Base displacement (m) and velocity (m/s) now."""
        return self.base.w, self.base.wd

    @property
    def frequency(self):
        """Instantaneous frequency in Hz of the last sample (sweep, sine tones), or ``None``."""
        return self.gen.frequency

    def period(self):
        """The statistics window in s now (docs/excitation.md, "The statistics window")."""
        return statistics_period(self.profile, self.requested_period, self.frequency)

    def expected_rms(self):
        """The profile's base-acceleration RMS in m/s^2 over the current window."""
        return expected_rms(self.profile, self.period(), self.frequency)

    def steps(self, n_steps, sim_time, dt, quantum, now):
        """Base motion of a tick: ``(n_steps, base arrays, None)``; never fewer steps."""
        return n_steps, self.base.fill(sim_time, dt, n_steps), None

    def end_segment(self):
        """Hold the base still where it is; return the base jump ``(dw, dv)``."""
        return self.base.hold()

    def restart(self, w_hold=None):
        """The same sequence again from the next tick, the base at rest at ``w_hold`` m
        (default: where it is); return the base jump ``(dw, dv)``."""
        return self.base.restart(w_hold)

    def update(self, settings, profile):
        """Apply a change of the same mode and rate live (the generator's ``update``:
        phase continuous, docs/excitation.md "Live changes") and the high-pass."""
        if type(profile) is not type(self.profile) or settings.excitation_rate != self.rate:
            raise ValueError('a new mode or rate needs a new follower')
        if profile != self.profile:
            self.gen.update(profile)
            self.profile = profile
        self.requested_period = settings.statistics_period
        self.base.set_highpass(settings.input_highpass)

    def take_window(self):
        """Close the diagnostics window: its measured RMS (m/s^2 or ``None``) is kept."""
        self.window_rms = self.base.take_rms()
        return {}

    def values(self):
        """What the diagnostics show of the excitation: ``{key: text}``."""
        f = self.frequency
        rms = self.window_rms
        return dict(excitation_frequency='n/a' if f is None else f'{f:.6g}',
                    base_accel_rms='n/a' if rms is None or not math.isfinite(rms)
                    else f'{rms:.6g}',
                    base_accel_rms_profile=f'{self.expected_rms():.6g}',
                    statistics_period=f'{self.period():.6g}')
