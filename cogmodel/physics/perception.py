"""Stability as a probability under perceptual noise (Battaglia, Hamrick & Tenenbaum 2013, PNAS).

People do not see a configuration's poses exactly; their "intuitive physics engine" simulates
samples of what they might be seeing and judges by the fraction that stand. Here a sample moves
every free block by Gaussian noise in x (``position_sd``, m) and angle (``angle_sd``, rad) and
scales the friction coefficient by ``exp(N(0, friction_sd))``, then runs the ordinary check
(:func:`cogmodel.physics.check_stability`, stopping early as always). A sample *stands* if its
verdict is stable and no free block left its pose by more than the scene's tolerances (the same
rule the rollout applies to the unperturbed check). Held blocks are not perturbed: the hand is
where it is.

Noise prior (fixed, never fitted to our data):

* ``position_sd`` = 0.2 block widths = 10 mm for the paper's 5 cm blocks: Battaglia et al.'s
  fitted perceptual position noise (sigma = 0.2, in units of a block's short side, their tower
  experiments with 3:1:1 blocks, like ours 2:1:1 on the short side).
* ``angle_sd`` = 2 deg: orientation discrimination thresholds for oblique lines (the "oblique
  effect": about 1 deg at the cardinal axes, about 2 deg oblique; Appelle 1972, Psych. Bull.;
  Orban, Vandenbussche & Vogels 1984, Vision Res.). Leaning blocks are oblique.
* ``friction_sd`` = 0.35 on the log scale: handbook static coefficients for wood on wood span
  0.25-0.5 (a factor of 2 = 2 sd below the model's 0.5).

Independent noise would push blocks into each other or lift them off their supports, which
no observer sees: the contacts are what a glance is sure of. So a sample keeps every contact of
the unperturbed scene (see :func:`perturbed`): the noise is in where along the touching
surfaces a block is, and at what angle, as Battaglia et al.'s horizontal position noise keeps a
tower's blocks stacked.

Sequential test: samples are drawn until the judgement "P(stable) >= ``decide_at``" is certain at
``confidence`` (the Wilson score interval of the fraction so far lies entirely on one side of
``decide_at``), or ``samples`` have been drawn. With all successes the test stops after
n > z^2 samples (4 at 95 %), so a clearly stable configuration costs 4 checks, each stopping as
early as the deterministic one. A configuration with no noise at all is judged by one
unperturbed check: every sample would be that one, so P(stable) is 0 or 1 and the verdict is
exactly the deterministic one.

Randomness: a configuration's samples start from the scene *as read*, its poses rounded to
:data:`READ_DECIMALS` decimals (:func:`as_read`), come from a generator seeded by (``seed``,
the content hash of that scene, and the held blocks), and are read in turn before they are
simulated. So they do not depend on which configuration is checked first, or in which process,
nor on the last bits of poses that the geometry computed (see :data:`READ_DECIMALS`).
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, replace
from statistics import NormalDist
from typing import ClassVar

import numpy as np

from cogmodel.cache import content_key
from cogmodel.model.parameters import Parameter
from cogmodel.physics.check import check_thresholds, displaced
from cogmodel.physics.engines import Engine
from cogmodel.physics.result import StabilitySettings
from cogmodel.scene import Block, Pose, Scene
from cogmodel.scene.planar import contact

#: Prior noise scales (see the module docstring for their sources).
POSITION_SD = 0.010  # 0.2 x the 5 cm block width
ANGLE_SD = math.radians(2.0)
FRICTION_SD = 0.35
#: Passes of the contact restoration over all blocks (table and block contacts alternate; after 3
#: every restored contact is within 10 um of its gap, far below what a photo resolves).
_RESOLVE_PASSES = 3
#: A scene's poses are read to this many decimals (1 um, 1 urad) before it is sampled. Poses the
#: geometry computes differ in their last bits across BLAS kernels (up to 7e-16 m on problem 3's
#: configurations). Seeded by the exact bits, a configuration drew other samples on another CPU,
#: and P(stable) moved with it (35 of 62 ``full-noisy`` plans of problems 3 and 23, natively
#: against ``OPENBLAS_CORETYPE=SandyBridge``, by up to 0.43). Seeded by the rounded poses but
#: perturbed from the exact ones, the samples still differed by about 1e-17 m, and that flipped
#: a sample on a knife edge: problem 18's three-block tower (B's x 2 ulp apart) had its 5th
#: sample fall under one kernel only, so its sequential test stopped at 17 of 24 standing there
#: and at 17 of 32 here (P(stable) .62 against .46 in five plans). The samples are read in turn:
#: the contact restoration's corner arithmetic (numpy matmul, so BLAS) moved their last bits too.
#: A micrometre is far below the noise (10 mm, 2 deg) and the restored contacts' precision
#: (10 um), and a pose's last-bit noise crosses a rounding edge about once in 1e9.
READ_DECIMALS = 6


@dataclass(frozen=True)
class Perception:
    """Perceptual noise on a configuration's poses and friction, and how it is sampled.

    ``samples`` is the most samples per configuration; ``confidence`` the level at which the
    sequential test stops early; ``decide_at`` the P(stable) the test decides against (0.5:
    sampling stops once it is certain whether standing or falling is the more likely outcome;
    P(stable) is the estimate at that point, with its standard error). ``seed`` names the
    random stream. P(stable) is a belief: it prices a plan's risk, it does not make blocks fall
    (see :mod:`cogmodel.model.rollout`).
    """

    position_sd: float = POSITION_SD
    angle_sd: float = ANGLE_SD
    friction_sd: float = FRICTION_SD
    samples: int = 32
    seed: int = 0
    confidence: float = 0.95
    decide_at: float = 0.5
    #: Bounds: no noise up to a block's half width (25 mm), 20 deg, a factor e^1.5 = 4.5.
    parameters: ClassVar[tuple[Parameter, ...]] = (
        Parameter("position_sd", 0.0, 0.025, "m", "perceptual noise sd of a block's x"),
        Parameter("angle_sd", 0.0, math.radians(20.0), "rad", "perceptual noise sd of an angle"),
        Parameter("friction_sd", 0.0, 1.5, "log units", "sd of log friction"),
    )

    def __post_init__(self) -> None:
        for name in ("position_sd", "angle_sd", "friction_sd"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"Perception.{name} must be >= 0, got {getattr(self, name)}")
        if self.samples < 1:
            raise ValueError(f"Perception.samples must be at least 1, got {self.samples}")
        if not 0 < self.confidence < 1 or not 0 < self.decide_at < 1:
            raise ValueError("Perception.confidence and decide_at must lie in (0, 1)")

    @property
    def noiseless(self) -> bool:
        return self.position_sd == 0 and self.angle_sd == 0 and self.friction_sd == 0


@dataclass(frozen=True)
class PerceivedStability:
    """A configuration's P(stable) from ``n`` samples, ``standing`` of which stood."""

    n: int
    standing: int

    @property
    def p_stable(self) -> float:
        return self.standing / self.n

    @property
    def se(self) -> float:
        """Monte-Carlo standard error of ``p_stable``, sqrt(p (1 - p) / n)."""
        p = self.p_stable
        return math.sqrt(p * (1 - p) / self.n)


def wilson_interval(standing: int, n: int, confidence: float) -> tuple[float, float]:
    """The Wilson score interval of a binomial proportion (two-sided, at ``confidence``)."""
    z = NormalDist().inv_cdf(0.5 + confidence / 2)
    p = standing / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return centre - half, centre + half


def as_read(scene: Scene) -> Scene:
    """The scene with its poses read to :data:`READ_DECIMALS` decimals: what samples start from."""
    read = {  # + 0.0: a -0.0 (a tiny negative read as zero) is 0.0
        b.name: Pose(*(round(v, READ_DECIMALS) + 0.0 for v in (b.pose.x, b.pose.z, b.pose.angle)))
        for b in scene.blocks
    }
    return scene.with_poses(read)


def _generator(perception: Perception, seen: Scene, held: frozenset[str]) -> np.random.Generator:
    """The configuration's own random stream; ``seen`` is the scene :func:`as_read`."""
    digest = content_key("perception-sample", (seen, sorted(held)))
    return np.random.default_rng([perception.seed, int(digest[:16], 16)])


def samples(scene: Scene, held: frozenset[str], perception: Perception) -> Iterator[Scene]:
    """The configuration's perceived samples, in order: perturbed from the scene
    :func:`as_read`, with its own random stream, and read in turn (see :data:`READ_DECIMALS`)."""
    seen = as_read(scene)
    rng = _generator(perception, seen, held)
    gaps = gaps_of(seen)
    while True:  # read too: the contact restoration's corners go through BLAS
        yield as_read(perturbed(seen, held, rng, perception, gaps))


def _lowest(block: Block) -> float:
    return float(block.corners()[:, 1].min())


def _far_apart(a: Block, b: Block, margin: float) -> bool:
    """Bounding circles more than ``margin`` apart: no contact test needed."""
    reach = math.hypot(a.width, a.height) / 2 + math.hypot(b.width, b.height) / 2 + margin
    return math.hypot(a.pose.x - b.pose.x, a.pose.z - b.pose.z) > reach


def gaps_of(scene: Scene) -> dict[tuple[str, str], float]:
    """The gap between every two blocks that could touch (others are left out: far apart)."""
    return {
        (a.name, b.name): contact(a.corners(), b.corners()).gap
        for a in scene.blocks
        for b in scene.blocks
        if a.name != b.name and not _far_apart(a, b, scene.tolerances.contact)
    }


def perturbed(
    scene: Scene,
    held: frozenset[str],
    rng: np.random.Generator,
    perception: Perception,
    gaps: dict[tuple[str, str], float] | None = None,
) -> Scene:
    """One sample of the perceived scene: free blocks moved by noise, contacts kept.

    What an observer sees for certain is which surfaces touch; the noise is in where along them
    and at what angle. So after the noise each free block (lowest first) is moved back onto the
    table if it stood on it, and along the contact normal onto every block it touched, by the
    least motion that restores the unperturbed gap; blocks that did not touch are only pushed
    apart if they now overlap. ``gaps`` is :func:`gaps_of` the scene, if the caller has it.
    """
    free = [b for b in scene.blocks if b.name not in held]
    noise = rng.standard_normal((len(free), 2))
    friction = scene.table.friction * math.exp(perception.friction_sd * rng.standard_normal())
    blocks = {b.name: b for b in scene.blocks}
    original = dict(blocks)
    for b, (dx, da) in zip(free, noise, strict=True):
        p = b.pose
        blocks[b.name] = b.moved(
            Pose(p.x + perception.position_sd * dx, p.z, p.angle + perception.angle_sd * da)
        )
    contact_tol = scene.tolerances.contact
    gaps = gaps_of(scene) if gaps is None else gaps
    order = sorted((b.name for b in free), key=lambda n: _lowest(original[n]))
    for _ in range(_RESOLVE_PASSES):
        for name in order:
            block = blocks[name]
            floor = _lowest(original[name])
            on_table = floor <= contact_tol
            lift = floor - _lowest(block)
            if on_table or lift > 0:
                block = block.moved(replace(block.pose, z=block.pose.z + lift))
            for other in scene.names:
                if other == name or (
                    (name, other) not in gaps and _far_apart(block, blocks[other], contact_tol)
                ):
                    continue
                c = contact(block.corners(), blocks[other].corners())
                target = gaps.get((name, other), math.inf)
                # > 0: push apart along the normal; < 0: pull together (only onto a contact).
                shift = target - c.gap if target <= contact_tol else max(0.0, -c.gap)
                if shift != 0:
                    nx, nz = c.normal
                    p = block.pose
                    block = block.moved(replace(p, x=p.x + shift * nx, z=p.z + shift * nz))
            blocks[name] = block
    table = replace(scene.table, friction=friction)
    return replace(scene, blocks=tuple(blocks[n] for n in scene.names), table=table)


def sample_stands(
    scene: Scene,
    held: frozenset[str],
    engine: Engine,
    settings: StabilitySettings,
    thresholds: tuple[float, ...],
    settle: bool = False,
) -> tuple[bool, ...]:
    """Whether one (perturbed) scene stands at each of ``thresholds``: a stable verdict and no
    free block displaced (``settle``: judged from the poses at rest, as the rollout judges the
    unperturbed check)."""
    results = check_thresholds(
        scene, thresholds, engine=engine, held=held, settle=settle, settings=settings
    )
    return tuple(r.stable and not displaced(scene, r.final_scene(scene), held) for r in results)


def perceived_stability(
    scene: Scene,
    perception: Perception,
    *,
    engine: Engine,
    held: frozenset[str] = frozenset(),
    settings: StabilitySettings | None = None,
) -> PerceivedStability:
    """P(stable) of a configuration under ``perception``'s noise (see the module docstring)."""
    settings = settings or StabilitySettings()
    return perceived_stabilities(
        scene, perception, (settings.threshold,), engine=engine, held=held, settings=settings
    )[0]


def perceived_stabilities(
    scene: Scene,
    perception: Perception,
    thresholds: tuple[float, ...],
    *,
    engine: Engine,
    held: frozenset[str] = frozenset(),
    settings: StabilitySettings | None = None,
) -> tuple[PerceivedStability, ...]:
    """:func:`perceived_stability` at each of ``thresholds`` (``settings``' own is not read),
    each exactly as alone: every threshold reads the same samples in the same order and stops
    by its own sequential test, and a sample is simulated once for the thresholds still
    sampling (:func:`~cogmodel.physics.check.check_thresholds`)."""
    settings = settings or StabilitySettings()
    if perception.noiseless:
        stands = sample_stands(scene, held, engine, settings, thresholds, settle=True)
        return tuple(PerceivedStability(1, int(s)) for s in stands)
    standing = [0] * len(thresholds)
    found: dict[int, PerceivedStability] = {}
    drawn = samples(scene, held, perception)
    for n in range(1, perception.samples + 1):
        sampling = [j for j in range(len(thresholds)) if j not in found]
        stands = sample_stands(
            next(drawn), held, engine, settings, tuple(thresholds[j] for j in sampling)
        )
        for j, stood in zip(sampling, stands, strict=True):
            standing[j] += stood
            low, high = wilson_interval(standing[j], n, perception.confidence)
            if low >= perception.decide_at or high < perception.decide_at:
                found[j] = PerceivedStability(n, standing[j])
        if len(found) == len(thresholds):
            break
    return tuple(
        found.get(j, PerceivedStability(perception.samples, standing[j]))
        for j in range(len(thresholds))
    )
