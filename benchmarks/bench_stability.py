"""Stability check: milliseconds per check and verdicts, fast vs reference settings, both engines.

    python benchmarks/bench_stability.py [--problems PATH] [--repeat N] [--detectors]

Prints, per engine, the mean time per check over the problem file's configurations with the
default (fast) settings and with the reference settings (smaller steps, full second, fresh DART
world per check), how many verdicts agree, and the full-second statistic of the probe scenes
(resting ones read ~0 J, falling ones well above the 0.1 J threshold). ``--detectors`` also
compares DART's collision detectors on the configurations.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

from cogmodel.physics import DART, ENGINES, Engine, StabilitySettings, check_stability
from cogmodel.physics.probes import PROBES, H, W, scene
from cogmodel.scene import DEFAULT_PROBLEMS, Scene, load_problems


def timed_checks(
    scenes: tuple[Scene, ...], engine: Engine, settings: StabilitySettings, repeat: int
):
    """(CPU ms per check, wall ms per check, results of the last round).

    CPU time is the figure to compare: on a shared machine wall time also counts other work.
    """
    results = [check_stability(s, engine=engine, settings=settings) for s in scenes]  # warm up
    cpu, wall = time.process_time(), time.perf_counter()
    for _ in range(repeat):
        results = [check_stability(s, engine=engine, settings=settings) for s in scenes]
    n = repeat * len(scenes)
    return (
        (time.process_time() - cpu) * 1000 / n,
        (time.perf_counter() - wall) * 1000 / n,
        results,
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--problems", default=str(DEFAULT_PROBLEMS))
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--detectors", action="store_true")
    args = parser.parse_args()

    scenes = load_problems(args.problems).configurations
    fast = StabilitySettings()
    reference = fast.reference()
    print(f"{len(scenes)} configurations from {args.problems}")
    print(
        f"fast: DART step {fast.dart_time_step * 1e3:g} ms, pymunk step "
        f"{fast.pymunk_time_step * 1e3:g} ms, early stop, reused DART worlds; reference: "
        f"{reference.dart_time_step * 1e3:g} / {reference.pymunk_time_step * 1e3:g} ms, "
        "full second, fresh worlds"
    )
    for engine in ENGINES.values():
        cpu_fast, wall_fast, res_fast = timed_checks(scenes, engine, fast, args.repeat)
        cpu_ref, wall_ref, res_ref = timed_checks(scenes, engine, reference, 1)
        agree = sum(a.stable == b.stable for a, b in zip(res_fast, res_ref, strict=True))
        early = sum(r.stopped_early for r in res_fast)
        print(
            f"{engine.name:>6}: fast {cpu_fast:6.2f} ms/check CPU ({wall_fast:.2f} wall; {early}/"
            f"{len(scenes)} stopped early), reference {cpu_ref:6.1f} ms/check CPU "
            f"({wall_ref:.1f} wall), verdicts agree {agree}/{len(scenes)}"
        )
        for config, a, b in zip(scenes, res_fast, res_ref, strict=True):
            if not (a.stable and b.stable):
                print(
                    f"        configuration {config.id}: fast "
                    f"{'stable' if a.stable else 'UNSTABLE'}"
                    f" {a.energy:.3g} J, reference {'stable' if b.stable else 'UNSTABLE'}"
                    f" {b.energy:.3g} J"
                )
        resting = [r.energy for r in res_ref if r.stable]
        if resting:
            print(
                f"        max statistic of a stable configuration (reference): {max(resting):.3g} J"
            )

    full = replace(fast, early_stop=False)
    if args.detectors:
        print("DART collision detectors (fast settings otherwise):")
        base = [r.stable for r in timed_checks(scenes, DART, fast, 1)[2]]
        for detector in ("dart", "fcl", "bullet", "ode"):
            cpu, _, res = timed_checks(scenes, DART, replace(fast, dart_collision=detector), 1)
            agree = sum(r.stable == b for r, b in zip(res, base, strict=True))
            print(
                f"  {detector:>6}: {cpu:5.2f} ms/check CPU, "
                f"verdicts as 'dart' {agree}/{len(scenes)}"
            )

    print(
        "near the tipping point: B on A, centre d past A's edge (fast verdict / full-second sum):"
    )
    for engine in ENGINES.values():
        cells = []
        for d in (-0.001, -0.0002, 0.0, 0.00005, 0.0002, 0.001):
            s = scene((0.0, H / 2, 0.0), (W / 2 + d, 1.5 * H, 0.0))
            a = check_stability(s, engine=engine)
            b = check_stability(s, engine=engine, settings=full)
            mark = "" if a.stable == b.stable else " DISAGREE"
            cells.append(f"{d * 1e3:+.2f} mm {'S' if a.stable else 'U'}/{b.energy:.2g} J{mark}")
        print(f"  {engine.name:>6}: " + ", ".join(cells))

    print(f"probe scenes, full-second statistic (threshold {fast.threshold} J):")
    for probe in PROBES:
        energies = [
            check_stability(probe.scene, engine=e, held=probe.held, settings=full).energy
            for e in ENGINES.values()
        ]
        cells = "  ".join(f"{e} {x:9.3g} J" for e, x in zip(ENGINES, energies, strict=True))
        print(f"  {probe.name:<30} expected {'stable  ' if probe.stable else 'UNSTABLE'}  {cells}")


if __name__ == "__main__":
    main()
