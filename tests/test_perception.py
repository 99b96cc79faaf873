"""Probabilistic physics: P(stable) under perceptual noise, and how plans read it."""

from __future__ import annotations

import itertools
import math
from dataclasses import replace

import numpy as np
import pytest

from cogmodel.cache import Cache
from cogmodel.errors import CogmodelError
from cogmodel.model.costs import FullCost
from cogmodel.model.outcome import PlanOutcome
from cogmodel.model.parameters import set_values
from cogmodel.model.parts import Execution, Physics
from cogmodel.model.rollout import Rollouts
from cogmodel.physics import (
    DART,
    PerceivedStability,
    Perception,
    StabilitySettings,
    check_stability,
    check_thresholds,
    displaced,
    perceived_stabilities,
    perceived_stability,
)
from cogmodel.physics.perception import (
    _generator,
    as_read,
    perturbed,
    samples,
    wilson_interval,
)
from cogmodel.physics.probes import LEANING, UPRIGHT, scene, tilted_pose
from cogmodel.scene import Pose, load_problems
from cogmodel.scene.planar import contact
from cogmodel.variants import FULL, PRESETS

CONFIGURATIONS = load_problems().configurations
ZERO = Perception(position_sd=0.0, angle_sd=0.0, friction_sd=0.0)
TINY = Perception(position_sd=1e-9, angle_sd=1e-9, friction_sd=1e-9)


def deterministic_stands(s) -> bool:
    """The rollout's deterministic rule: a stable verdict, and nothing displaced at rest."""
    r = check_stability(s, engine=DART, settle=True)
    return r.stable and not displaced(s, r.final_scene(s), frozenset())


@pytest.fixture(scope="module")
def deterministic() -> list[bool]:
    return [deterministic_stands(s) for s in CONFIGURATIONS]


def test_zero_noise_reproduces_every_deterministic_verdict(deterministic) -> None:
    for s, stands in zip(CONFIGURATIONS, deterministic, strict=True):
        p = perceived_stability(s, ZERO, engine=DART)
        assert (p.n, p.p_stable) == (1, float(stands)), s.id


def test_tiny_noise_through_the_sampling_path_gives_the_same_verdicts(deterministic) -> None:
    for s, stands in zip(CONFIGURATIONS, deterministic, strict=True):
        p = perceived_stability(s, TINY, engine=DART)
        assert (p.p_stable >= 0.5) == stands, s.id
        assert p.n == 4  # all agree: the Wilson bound decides after n > z^2 = 3.84 samples


def test_sequential_test_stops_once_the_verdict_is_certain() -> None:
    stable = perceived_stability(UPRIGHT, Perception(), engine=DART)
    falls = perceived_stability(scene(tilted_pose(0.6)), Perception(), engine=DART)
    assert (stable.n, stable.p_stable) == (4, 1.0)
    assert (falls.n, falls.p_stable) == (4, 0.0)
    # A configuration near P = 0.5 (9, 17 of 32 standing under the default noise) draws more.
    edge = perceived_stability(CONFIGURATIONS[9], Perception(), engine=DART)
    assert 4 < edge.n <= Perception().samples


def test_wilson_interval() -> None:
    low, high = wilson_interval(4, 4, 0.95)
    assert low == pytest.approx(4 / (4 + 1.959964**2), rel=1e-6) and high == pytest.approx(1.0)
    low, high = wilson_interval(5, 10, 0.95)
    assert low < 0.5 < high and low + high == pytest.approx(1.0)


def test_samples_do_not_depend_on_order_and_follow_the_seed() -> None:
    a, b = CONFIGURATIONS[4], CONFIGURATIONS[33]
    first = [perceived_stability(s, Perception(), engine=DART) for s in (a, b)]
    second = [perceived_stability(s, Perception(), engine=DART) for s in (b, a)][::-1]
    assert first == second
    rng = np.random.default_rng
    s1 = perturbed(a, frozenset(), rng(1), Perception())
    assert s1 == perturbed(a, frozenset(), rng(1), Perception())
    assert s1 != perturbed(a, frozenset(), rng(2), Perception())


def _nudged(s, direction: float):
    """``s`` with every block's x, z and angle one ulp towards ``direction``."""
    blocks = [
        b.moved(
            Pose(*(float(np.nextafter(v, direction)) for v in (b.pose.x, b.pose.z, b.pose.angle)))
        )
        for b in s.blocks
    ]
    return replace(s, blocks=tuple(blocks))


def test_samples_do_not_move_with_the_last_bits_of_the_poses() -> None:
    """Poses the geometry computes differ in their last bits across BLAS kernels; the samples,
    and so P(stable), must not (one ulp in x moved configuration 33 from 13 to 17 of 32
    standing when the seed hashed the exact bits). A millimetre is another configuration."""
    for s in (CONFIGURATIONS[9], CONFIGURATIONS[14]):  # near P = 0.5: they draw many samples
        p = perceived_stability(s, Perception(), engine=DART)
        assert p.n > 4
        for direction in (np.inf, -np.inf):  # -inf also turns a 0.0 angle into a tiny negative
            nudged = _nudged(s, direction)
            assert nudged != s
            assert perceived_stability(nudged, Perception(), engine=DART) == p, s.id
        draw = _generator(Perception(), as_read(s), frozenset()).standard_normal(4)
        moved = replace(
            s, blocks=tuple(b.moved(replace(b.pose, x=b.pose.x + 1e-3)) for b in s.blocks)
        )
        assert not np.array_equal(
            _generator(Perception(), as_read(moved), frozenset()).standard_normal(4), draw
        )


#: Problem 18's tower (Y, B, R upright) as the geometry left it natively and under
#: ``OPENBLAS_CORETYPE=SandyBridge``: B's x is 2 ulp apart. Perturbed from these exact poses, the
#: 5th sample fell under one kernel only (17 of 24 against 17 of 32 standing).
TOWER_18 = {
    "R": Pose(float.fromhex("0x1.ff2e48e8a71dep-9"), 0.25, 0.0),
    "Y": Pose(0.0, 0.05, 0.0),
}
TOWER_18_B = ("0x1.b089a02752544p-9", "0x1.b089a02752546p-9")


def test_samples_are_bit_identical_when_poses_differ_in_their_last_bits() -> None:
    """The samples start from the scene as read (1 um), so a knife-edge sample cannot fall
    under one CPU's poses and stand under the other's."""
    base = load_problems().problem(18).initial
    towers = [
        base.with_poses(TOWER_18 | {"B": Pose(float.fromhex(x), 0.15, 0.0)}) for x in TOWER_18_B
    ]
    assert towers[0] != towers[1] and as_read(towers[0]) == as_read(towers[1])
    first = [list(itertools.islice(samples(t, frozenset(), Perception()), 32)) for t in towers]
    assert first[0] == first[1]
    p = [perceived_stability(t, Perception(), engine=DART) for t in towers]
    assert p[0] == p[1] and p[0].n > 4, p


def test_a_perceived_scene_keeps_its_contacts_and_held_blocks() -> None:
    noisy = Perception(position_sd=0.01, angle_sd=math.radians(5))
    for seed in range(20):
        s = perturbed(LEANING, frozenset(), np.random.default_rng(seed), noisy)
        a, b = s.block("A"), s.block("B")
        assert abs(contact(b.corners(), a.corners()).gap) < 1e-5  # 3 passes: within 10 um
        assert min(a.corners()[:, 1].min(), b.corners()[:, 1].min()) == pytest.approx(0, abs=1e-5)
        assert s.table.friction != LEANING.table.friction
        held = perturbed(LEANING, frozenset("A"), np.random.default_rng(seed), noisy)
        assert held.block("A") == LEANING.block("A")


def test_perception_declares_bounded_parameters() -> None:
    names = [p.name for p in Perception.parameters]
    assert names == ["position_sd", "angle_sd", "friction_sd"]
    assert set_values(Perception(), {"position_sd": 0.002}).position_sd == 0.002
    with pytest.raises(CogmodelError, match="outside its bounds"):
        set_values(Perception(), {"position_sd": 0.5})
    with pytest.raises(ValueError, match="angle_sd"):
        Perception(angle_sd=-1.0)


def test_friction_is_written_into_a_reused_world() -> None:
    verdicts = []
    for friction in (0.05, 0.9, 0.5):
        s = replace(LEANING, table=replace(LEANING.table, friction=friction))
        reused = check_stability(s, engine=DART)
        fresh = check_stability(s, engine=DART, settings=StabilitySettings(reuse_worlds=False))
        assert reused == fresh
        verdicts.append(reused.stable)
    assert verdicts == [False, True, True]  # on ice the leaning block slides down


def test_plan_p_stable_is_the_product_and_falls_are_expected_costs() -> None:
    plan = next(iter(FULL.plan_set.solve(load_problems().problem(4)).plans))
    parts = (PerceivedStability(10, 9), PerceivedStability(20, 10))
    out = PlanOutcome(plan, "dart", True, perceived=parts)
    assert out.p_stable == pytest.approx(0.45)
    se = math.hypot(math.sqrt(0.09 / 10) * 0.5, math.sqrt(0.25 / 20) * 0.9)
    assert out.p_stable_se == pytest.approx(se)
    assert out.expected_falls == pytest.approx(0.1 + 0.5)
    cost = FullCost()(out) - FullCost()(replace(out, perceived=None))
    assert cost == pytest.approx(0.5 * 0.6)
    assert PlanOutcome(plan, "dart", True).p_stable is None


def test_noisy_presets() -> None:
    for name, base in (("full-noisy", "full"), ("full-efficient-noisy", "full-efficient")):
        v = PRESETS[name]
        assert v.physics.perception == Perception()
        assert v.swap(base, physics=PRESETS[base].physics) == PRESETS[base]


@pytest.mark.slow
def test_zero_noise_reproduces_every_plan_outcome() -> None:
    """Every plan of every paper problem (the full model's "all" set): the same outcome with and
    without a zero-noise perception. The project's cache is used (content-keyed, so it cannot
    give another answer): after ``make reproduce`` the geometry before any fall is warm."""
    problems = load_problems()
    zero = Execution(Physics(DART, perception=ZERO), FULL.body)
    for problem in problems.problems:
        i = problem.id
        rollouts = Rollouts(problem, Cache())
        for plan in FULL.plan_set.solve(problem).plans:
            det = rollouts.outcome(plan, FULL.plan_set, FULL.execution)
            noisy = rollouts.outcome(plan, FULL.plan_set, zero)
            assert replace(noisy, perceived=None) == det, (i, plan)
            fell = bool(det.falls) or det.failure == "fall"
            assert noisy.p_stable == (0.0 if fell else 1.0), (i, plan)
            # A plan that fails by a fall counts that last, fatal fall as well.
            fatal = det.failure == "fall"
            assert noisy.expected_falls == det.recoverable_falls + fatal, (i, plan)


def test_resting_energies_print_as_a_floor() -> None:
    from cogmodel.commands.stability import verdict_text

    assert verdict_text({"stable": True, "energy": 2.95e-9}) == "stable < 1e-6 J"
    assert verdict_text({"stable": True, "energy": 1.88e-9}) == "stable < 1e-6 J"
    assert verdict_text({"stable": False, "energy": 0.1042}) == "UNSTABLE 1.04e-01 J"


THRESHOLDS = (0.05, 0.1, 0.2)


def test_thresholds_checked_together_are_each_as_alone() -> None:
    """One simulation serves several thresholds (the specification curve's three): each verdict,
    energy and pose is the one a check at that threshold alone gives, settled or not."""
    base = StabilitySettings()
    for s in (*CONFIGURATIONS[:12], LEANING, scene(tilted_pose(0.6))):
        for settle in (False, True):
            together = check_thresholds(s, THRESHOLDS, engine=DART, settle=settle)
            alone = tuple(
                check_stability(s, engine=DART, settle=settle, settings=replace(base, threshold=t))
                for t in THRESHOLDS
            )
            assert together == alone, (s.id, settle)


def test_perceived_stabilities_together_are_each_as_alone() -> None:
    for s in (CONFIGURATIONS[9], CONFIGURATIONS[14], CONFIGURATIONS[27]):
        together = perceived_stabilities(s, Perception(), THRESHOLDS, engine=DART)
        alone = tuple(
            perceived_stability(
                s, Perception(), engine=DART, settings=StabilitySettings(threshold=t)
            )
            for t in THRESHOLDS
        )
        assert together == alone, s.id
    assert len(set(together)) == 3  # configuration 27: each threshold stops elsewhere


def test_a_rollout_checks_sibling_thresholds_together_as_each_alone(tmp_path) -> None:
    """Rollouts given the curve's physics at three thresholds, DART and DART under noise (as a
    task of ``cogmodel multiverse`` is), give every plan the outcome a rollout of each physics
    alone gives: problem 8's plans fall and recover, so settled verdicts are shared too."""
    problem = load_problems().problem(8)
    variant = PRESETS["full-efficient-noisy"]
    executions = [
        replace(variant.execution, physics=Physics(DART, StabilitySettings(threshold=t), p))
        for t in THRESHOLDS
        for p in (Perception(), None)
    ]
    plans = variant.plan_set.solve(problem).plans
    together = Rollouts(problem, Cache(tmp_path / "together"), (e.physics for e in executions))
    alone_cache = Cache(tmp_path / "alone")
    falls = 0
    for e in executions:
        alone = Rollouts(problem, alone_cache)
        for plan in plans:
            expected = alone.outcome(plan, variant.plan_set, e)
            assert together.outcome(plan, variant.plan_set, e) == expected, (e.physics, plan)
            falls += len(expected.falls)
    assert falls > 0
    kinds = {kind for (kind, _), _, _ in together._shared}
    assert kinds == {"verdict", "perceived"}  # and it did check them together
