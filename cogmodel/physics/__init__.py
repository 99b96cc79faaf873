"""Stage 4: is a configuration physically stable? DART in 3D (main), pymunk in 2D (ablation).

The paper: "physically instantiating it in a physics engine and measuring the total kinetic
energy over a total simulation duration of 1 sec with a burn-in period of 100 msecs. We reject a
solution if the total kinetic energy exceeds an empirically determined threshold of 0.1 joules."

"Total" has to mean a sum over time: a toppling 50 g block never holds more than ~0.012 J at
any instant, so no instantaneous reading could reach 0.1 J. The statistic here is the sum of the
free blocks' kinetic energy (translational + rotational) sampled every 1 ms (1 kHz, linearly
interpolated between engine steps, so it does not depend on the engine's step) at
t = 0.1, 0.101, ..., 0.999 s, in joules. Measured (``benchmarks/bench_stability.py``): resting
scenes read below 1e-6 J, a single block tipping over from the table ~0.7 J, one falling off a
block or a tower 1.7-8 J: the threshold 0.1 J is 1e5 times a resting scene's reading and at
least 6 times below a fall's.
Threshold, duration, burn-in and sampling rate are :class:`StabilitySettings` fields with these
defaults. Below :data:`ENERGY_FLOOR` (1e-6 J) a reading is DART's contact noise, whose last
digits differ from run to run (configuration 33 read 1.88e-9 J in one run, 2.95e-9 J in
another), so reports print such readings as "< 1e-6 J".

A check stops early once its verdict is certain: the sum has passed the threshold (it only
grows), or the blocks have been still over a 50 ms window ending at or after the burn-in (the
earliest stop is t = 0.1 s; still means total kinetic energy below
1e-7 J, i.e. a 50 g block slower than 2 mm/s, and not growing, which rules out the slow start of
a topple from near balance), so that even the largest energy seen in that window, held for the
rest of the second, would stay far under the threshold. ``settle=True`` runs an unstable scene
on until it is still, for the poses the blocks fall into.
"""

from cogmodel.physics.check import check_stability, check_thresholds, displaced
from cogmodel.physics.engines import DART, ENGINES, PYMUNK, Dart, Engine, Pymunk
from cogmodel.physics.perception import (
    PerceivedStability,
    Perception,
    perceived_stabilities,
    perceived_stability,
)
from cogmodel.physics.result import (
    ENERGY_FLOOR,
    SimulationError,
    StabilityResult,
    StabilitySettings,
)

__all__ = [
    "DART",
    "ENERGY_FLOOR",
    "ENGINES",
    "PYMUNK",
    "Dart",
    "Engine",
    "PerceivedStability",
    "Perception",
    "Pymunk",
    "SimulationError",
    "StabilityResult",
    "StabilitySettings",
    "check_stability",
    "check_thresholds",
    "displaced",
    "perceived_stabilities",
    "perceived_stability",
]
