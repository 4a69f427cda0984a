"""Base motion (w, w', w'') on the integration grid from an excitation generator.

:class:`GeneratedBase` stamps the samples of a shaker mode (:mod:`bolt_vib_ros.core.excitation`)
``t_start + k / rate`` in simulated seconds and feeds them, just ahead of each :meth:`fill`,
to the drift-free integrator of :mod:`bolt_vib_ros.core.base_input` (the ``topic`` mode's).
"""

import math

import numpy as np

from bolt_vib_ros.core.base_input import ACCEPTED, DROP_REASONS, MAX_ACCEL, BaseInput

#: Samples pushed beyond the end of a fill (the integrator's interval [t_k, t_k+1] needs
#: sample k + 3; one more for margin).
LOOKAHEAD = 4


class GeneratedBase(BaseInput):
    """The base acceleration of the generator ``gen`` (``block(n)``, ``reset()``, ``rate`` in
    Hz) integrated to base motion with the high-pass corner ``highpass`` (f_c, Hz), the base
    at rest at ``w_hold`` m to start."""

    def __init__(self, gen, highpass=5.0, w_hold=0.0):
        super().__init__(highpass, max_gap=math.inf)
        self.gen = gen
        self.w_hold = float(w_hold)
        #: Simulated time in s of the generator's sample 0 (set by the first fill).
        self.t_start = None
        self._pushed = 0        # generator samples given to the integrator
        self._sum_sq = 0.0      # of the samples pushed since the last take_rms()
        self._count = 0

    def fill(self, t0, dt, n_steps):
        """Base motion ``(w, w', w'')`` at the boundaries ``t0 + i dt``, i = 0..n_steps
        (arrays of ``n_steps + 1``); ``t0`` continues from the previous fill. The first
        fill, and the first after :meth:`end_segment` or :meth:`restart`, starts the generator's
        next sample at ``t0`` with the base at rest where it is held."""
        rate = self.gen.rate
        if not self.live:
            self.t_start = t0 - self._pushed / rate
        # The generator's samples until the integrator's horizon passes the fill's end.
        need = int(math.ceil((t0 + n_steps * dt - self.t_start) * rate)) + LOOKAHEAD
        if need > self._pushed:
            block = self.gen.block(need - self._pushed)
            self._sum_sq += float(block @ block)
            self._count += block.size
            stamps = self.t_start + np.arange(self._pushed, need, dtype=np.float64) / rate
            code = self.push_many(stamps, block, self.t_start + self._pushed / rate)
            if code != ACCEPTED:
                bad = block[~(np.isfinite(block) & (np.abs(block) <= MAX_ACCEL))]
                raise ValueError(f'generated base acceleration {bad[:1]} m/s^2 refused by '
                                 f'the integrator ({DROP_REASONS[code]})')
            self._pushed = need
        return super().fill(t0, dt, n_steps)

    def end_segment(self, w_hold=None):
        """Hold the base still where it is, or at ``w_hold`` m (pause, divergence); the next
        fill goes on with the generator's sequence (the few samples pushed ahead are skipped).

        :returns: the base jump ``(dw, dv)`` (m, m/s): the velocity drops to 0.
        """
        w_before, v_before = self.w, self.wd
        super().end_segment()
        if w_hold is not None:
            self.w_hold = float(w_hold)
        return self.w - w_before, -v_before

    def restart(self, w_hold=None):
        """:meth:`end_segment`, then the generator's sequence again from its start at the next
        fill; returns the base jump ``(dw, dv)``."""
        jump = self.end_segment(w_hold)
        self.gen.reset()
        self._pushed = 0
        return jump

    def take_rms(self):
        """RMS in m/s^2 of the base acceleration generated since the last call (``None``
        if none), for the diagnostics window."""
        if self._count == 0:
            return None
        rms = math.sqrt(self._sum_sq / self._count)
        self._sum_sq, self._count = 0.0, 0
        return rms
