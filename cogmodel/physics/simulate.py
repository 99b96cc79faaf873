"""The engine-independent part of a check: sampling the statistic, and when to stop.

An engine supplies a :class:`Simulation` (advance one internal step, report the free blocks'
kinetic energy and the planar poses); :func:`run` samples the energy at ``sample_rate``
(linearly interpolated between engine steps, so the statistic does not depend on the step) and
decides when the verdict is certain.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Protocol

from cogmodel.physics.result import SimulationError, StabilityResult, StabilitySettings
from cogmodel.scene import Pose

#: Kinetic energy (J) below which a scene counts as numerically still: 1e-10 J is a 50 g block at
#: 0.06 mm/s. Below it, "is the energy growing?" compares solver noise, so it is not asked.
NUMERICAL_REST = 1e-10


class Simulation(Protocol):
    """One loaded scene in one engine."""

    time_step: float

    def step(self) -> None:
        """Advance by ``time_step`` seconds."""

    def kinetic_energy(self) -> float:
        """Total kinetic energy of the free (not held) blocks, translational + rotational (J)."""

    def poses(self) -> tuple[tuple[str, Pose], ...]:
        """Current planar poses of all blocks, scene order."""


def planar_angle(initial: float, measured: float) -> float:
    """The measured angle expressed within half a turn of the block's initial angle.

    Engines report angles modulo a full turn; keeping the result next to the input angle makes
    "did it move?" a plain subtraction.
    """
    return initial + math.remainder(measured - initial, 2 * math.pi)


def _at_rest(recent: deque[float], rest_energy: float) -> bool:
    """Still for the whole window and not speeding up (a topple starting from near balance
    grows its energy ~3x per 50 ms; solver noise below NUMERICAL_REST is not compared)."""
    if len(recent) < (recent.maxlen or 0) or max(recent) >= rest_energy:
        return False
    values = list(recent)
    half = len(values) // 2
    return max(values[half:]) <= max(max(values[:half]), NUMERICAL_REST)


def run(
    sim: Simulation,
    settings: StabilitySettings,
    engine: str,
    settle: bool,
    thresholds: tuple[float, ...],
) -> tuple[StabilityResult, ...]:
    """Simulate until the verdict at each of ``thresholds`` is certain (or the full duration)
    and return the verdicts, in order (``settings``' own threshold is not read).

    With ``settle`` an unstable scene is simulated on until the blocks rest (at most
    ``settings.settle_cap`` s), so the returned poses are where they came to lie. The motion
    does not depend on the threshold, only when its verdict is certain: each verdict is taken
    at the step where a simulation for that threshold alone would stop, so it is the one that
    simulation returns, and several thresholds cost the longest of them, not their sum.
    """
    s = settings
    dt = sim.time_step
    n_samples = s.samples
    sample_dt = 1.0 / s.sample_rate
    recent: deque[float] = deque(maxlen=max(2, math.ceil(s.rest_window / dt - 1e-9)))
    total, k = 0.0, 0  # the statistic so far, and the index of the next sample
    t_prev, ke_prev = 0.0, 0.0  # blocks start at rest
    n_steps = math.ceil((s.settle_cap if settle else s.duration) / dt - 1e-9)
    results: dict[int, StabilityResult] = {}

    def result(threshold: float) -> StabilityResult:
        return StabilityResult(
            stable=total <= threshold,
            energy=total,
            final_poses=sim.poses(),
            engine=engine,
            stopped_early=k < n_samples,
        )

    for i in range(1, n_steps + 1):
        sim.step()
        t, ke = i * dt, sim.kinetic_energy()
        if not math.isfinite(ke):
            raise SimulationError(f"{engine}: kinetic energy became {ke} at t = {t:.3f} s")
        while k < n_samples:
            ts = s.burn_in + k * sample_dt
            if ts > t + 1e-12:
                break
            total += ke_prev + (ke - ke_prev) * (ts - t_prev) / dt
            k += 1
        t_prev, ke_prev = t, ke
        recent.append(ke)

        done = k >= n_samples
        resting = t >= s.burn_in - 1e-12 and _at_rest(recent, s.rest_energy)
        if settle and not resting:
            continue  # a settling run stops only at rest
        # the most the statistic can still reach, asked only at rest (as in the early stop)
        bound = total + (n_samples - k) * max(recent) if resting else math.inf
        for j, threshold in enumerate(thresholds):
            certain = done or (
                s.early_stop and (total > threshold or (resting and bound <= threshold))
            )
            if j not in results and certain and (resting or not settle):
                results[j] = result(threshold)
        if len(results) == len(thresholds):
            break
    return tuple(results[j] if j in results else result(th) for j, th in enumerate(thresholds))
