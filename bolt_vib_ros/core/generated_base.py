"""Base motion (w, w', w'') on the integration grid from an excitation generator.

The shaker's modes (:mod:`bolt_vib_ros.core.excitation`) give base acceleration samples at
the generator's rate; the model needs the base displacement, velocity and acceleration at
every step boundary. :class:`GeneratedBase` feeds the generator's samples, stamped
``t_start + k / rate`` in simulated seconds, to the drift-free integrator of
:mod:`bolt_vib_ros.core.base_input` (the same path as the ``topic`` mode's messages:
interpolation, high-passed double integration, no drift) just ahead of what each
:meth:`fill` needs, so a node only swaps its input follower for it.
"""

import math

from bolt_vib_ros.core.base_input import ACCEPTED, DROP_REASONS, BaseInput

#: Samples pushed beyond the end of a fill (the integrator's interval [t_k, t_k+1] needs
#: sample k + 3; one more for margin).
LOOKAHEAD = 4


class GeneratedBase:
    """A generator's base acceleration, integrated to base motion.

    :param gen: an excitation generator (``block(n)``, ``reset()``, ``rate`` in Hz).
    :param highpass: corner frequency f_c in Hz of the drift-free integrator.
    :param t_start: simulated time in s of the generator's sample 0.
    :param w_hold: base displacement in m to start from (the base starts at rest there).
    """

    def __init__(self, gen, highpass=5.0, t_start=0.0, w_hold=0.0):
        self.gen = gen
        self.base = BaseInput(highpass, max_gap=math.inf)
        self.base.w_hold = float(w_hold)
        self.t_start = float(t_start)
        self._pushed = 0        # generator samples given to the integrator

    @property
    def w(self):
        """Current base displacement in m."""
        return self.base.w

    @property
    def wd(self):
        """Current base velocity in m/s."""
        return self.base.wd

    def set_highpass(self, highpass):
        """Change the integrator's corner frequency in Hz (the state is kept)."""
        self.base.set_highpass(highpass)

    def _sample_time(self, k):
        return self.t_start + k / self.gen.rate

    def _top_up(self, t_end):
        """Push generator samples until the integrator's horizon passes ``t_end`` s."""
        rate = self.gen.rate
        need = int(math.ceil((t_end - self.t_start) * rate)) + LOOKAHEAD
        n = need - self._pushed
        if n <= 0:
            return
        block = self.gen.block(n)
        sim_time = self._sample_time(self._pushed)
        for i, value in enumerate(block):
            code = self.base.push(self._sample_time(self._pushed + i), float(value), sim_time)
            if code != ACCEPTED:
                raise ValueError(f'generated base acceleration {value!r} m/s^2 refused by '
                                 f'the integrator ({DROP_REASONS[code]})')
        self._pushed = need

    def fill(self, t0, dt, n_steps):
        """Base motion ``(w, w', w'')`` at the boundaries ``t0 + i dt``, i = 0..n_steps
        (arrays of ``n_steps + 1``); ``t0`` continues from the previous fill."""
        self._top_up(t0 + n_steps * dt)
        return self.base.fill(t0, dt, n_steps)

    def restart(self, t_start, w_hold=None):
        """Restart the generator's sequence at simulated time ``t_start`` s, the base at
        rest at ``w_hold`` m (default: where it is now)."""
        w = self.base.w if w_hold is None else float(w_hold)
        self.base.end_segment()
        self.base.w_hold = w
        self.gen.reset()
        self.t_start = float(t_start)
        self._pushed = 0
