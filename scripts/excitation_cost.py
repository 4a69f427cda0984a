"""Wall time of 0.5 s simulated with the analytic sine and with random excitation (the default
PSD at 20 kHz through GeneratedBase), alternating, in one process: docs/speed.md, "Random
excitation in the node"."""

import time
from bolt_vib_ros.core.excitation import generator, profile_from_settings
from bolt_vib_ros.core.generated_base import GeneratedBase
from bolt_vib_ros.core.parameters import BoltParameters, defaults
from bolt_vib_ros.core.simulate import Simulator
s = dict(defaults(), excitation='random')
prof = profile_from_settings(s)
for mode in ('sine', 'random', 'sine', 'random'):
    sim = Simulator(BoltParameters(), 1e-6)
    gb = GeneratedBase(generator(prof, 20000.0), 5.0) if mode == 'random' else None
    sim.advance(2000, 1000, gb.fill(0.0, 1e-6, 2000) if gb else None)
    t0 = time.perf_counter(); n = 5000
    for k in range(100):
        sim.advance(n, 1000, gb.fill(sim.time, 1e-6, n) if gb else None)
    wall = time.perf_counter() - t0
    print(f'{mode}: 0.5 s simulated in {wall:.3f} s wall, rtf {0.5 / wall:.2f}')
