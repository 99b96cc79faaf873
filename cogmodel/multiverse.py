"""A specification curve (Simonsohn, Simmons & Nelson 2020, Nature Human Behaviour) over the
modelling choices the paper leaves open, and whether its claims survive them.

A :class:`Specification` is one answer to every open choice: the Fix rule, the plan-set bound,
the choice rule, the temperature (beta = 1, the paper's formula, or fitted), the lapse (none or
fitted), the physics engine and its stability threshold. :func:`grid` is their product minus
the combinations that mean nothing (a threshold without physics: :data:`EXCLUDED` says which and
:func:`excluded` counts them). Each specification turns the paper's four variants
(:data:`~cogmodel.model.variants.PAPER_VARIANTS`) into its own by swapping their parts
(:data:`PART_SWAPS`; the symbolic variants keep their "no physics"), and :func:`run` fits each one
to each experiment, cross-validates it (leave one problem out), bootstraps it on one shared set of
resamples, and tests the paper's claims (:data:`CLAIMS`) with the paired bootstrap.

Variants that several specifications share (the symbolic ones do not depend on the physics) are
predicted and fitted once. Predictions go through :func:`~cogmodel.model.predict.run_model` and
its disk cache, and the fits through the same cache by content, so a second run fits only what
it has not fitted before.

Extension point: a new physics is one more entry in :data:`PHYSICS` (a label and how it builds
the :class:`~cogmodel.model.parts.Physics` part at a threshold); a new open choice is one more
field of :class:`Specification`, one more entry of :data:`CHOICES` and, if it is a part, one more
entry of :data:`PART_SWAPS`.

:func:`write` also leaves ``specifications.json``: the claims' sentences and the key of the inputs
they were computed from (:func:`inputs_key`), which ``cogmodel reproduce`` reads to put the
robustness sentence in its summary, or to say that the curve is stale (:func:`robustness`).
"""

from __future__ import annotations

import itertools
import json
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path

import numpy as np
import pandas as pd

from cogmodel.cache import Cache, canonical, code_fingerprint, content_key
from cogmodel.errors import CogmodelError
from cogmodel.fileio import atomic_write, save_figure, write_rows
from cogmodel.fitting.analysis import fitting_code, prediction_content
from cogmodel.fitting.blas import one_blas_thread
from cogmodel.fitting.bootstrap import (
    R_TIE,
    BootstrapFit,
    Comparison,
    Resamples,
    compare,
    draw,
    refit,
)
from cogmodel.fitting.crossval import cross_validate
from cogmodel.fitting.data import Observations, experiments
from cogmodel.fitting.fit import fit
from cogmodel.fitting.spec import Predictions, make_spec
from cogmodel.model.choice import ChoiceRule, MeanRule, SumRule
from cogmodel.model.parts import Physics
from cogmodel.model.predict import ModelRun, run_model
from cogmodel.model.rollout import rollout_code
from cogmodel.model.variants import PAPER_VARIANTS, PRESETS, Variant
from cogmodel.physics import DART, PYMUNK, Perception, StabilitySettings
from cogmodel.processes import cached_or_computed
from cogmodel.scene import Problem

#: The physics choice, by the label the outputs use: how each builds the Physics part at a
#: stability threshold ("none": no physics check; "dart-noisy": DART under the perceptual-noise
#: prior, :class:`~cogmodel.physics.Perception`, as in the ``full-noisy`` presets).
PHYSICS: dict[str, Callable[[StabilitySettings], Physics] | None] = {
    "none": None,
    "dart": lambda stability: Physics(DART, stability),
    "pymunk": lambda stability: Physics(PYMUNK, stability),
    "dart-noisy": lambda stability: Physics(DART, stability, perception=Perception()),
}
#: The choice rules, by label.
RULES: dict[str, type[ChoiceRule]] = {"sum": SumRule, "mean": MeanRule}

#: Every open choice and its options, in the order of :class:`Specification`'s fields. The first
#: option of each is not privileged; the paper's own specification is :data:`PAPER`.
CHOICES: dict[str, tuple[object, ...]] = {
    "fix_rule": ("final", "relative"),
    "max_extra_moves": (0, 2, 4),
    "choice_rule": tuple(RULES),
    "temperature": ("fixed", "fitted"),
    "lapse_rate": ("none", "fitted"),
    "physics": tuple(PHYSICS),
    "threshold": (0.05, 0.1, 0.2),
}
#: The combinations that mean nothing, and why: they are left out of :func:`grid` (and counted).
EXCLUDED = {
    "physics none with a threshold other than 0.1": (
        "without a physics check the stability threshold is never read, so its three values "
        "would be one specification three times; it is kept once, at the default 0.1"
    ),
}


@dataclass(frozen=True)
class Specification:
    """One answer to every open choice (see :data:`CHOICES` for the options).

    ``temperature``: beta ``fixed`` at 1 (the paper's formula, which has none) or ``fitted``;
    ``lapse_rate``: ``none`` or ``fitted`` (in [0, 0.99]); ``threshold``: the stability
    threshold (J) of the physics check (never read without physics: kept at the default 0.1).
    """

    fix_rule: str = "final"
    max_extra_moves: int = 2
    choice_rule: str = "sum"
    temperature: str = "fixed"
    lapse_rate: str = "none"
    physics: str = "dart"
    threshold: float = 0.1

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if value not in CHOICES[f.name]:
                raise CogmodelError(
                    f"specification {f.name}: {value!r} is not one of {CHOICES[f.name]}"
                )

    @property
    def label(self) -> str:
        """A compact name, ``final/2/sum/beta-fixed/lapse-none/dart@0.1``."""
        physics = f"{self.physics}@{self.threshold:g}" if self.has_physics else self.physics
        return (
            f"{self.fix_rule}/{self.max_extra_moves}/{self.choice_rule}/beta-{self.temperature}/"
            f"lapse-{self.lapse_rate}/{physics}"
        )

    @property
    def has_physics(self) -> bool:
        return self.physics != "none"

    @property
    def free(self) -> tuple[str, ...]:
        """The fitted parameters (none: the paper's formula as it stands)."""
        return (("beta",) if self.temperature == "fitted" else ()) + (
            ("lapse",) if self.lapse_rate == "fitted" else ()
        )

    def variant(self, base: Variant) -> Variant:
        """``base`` (a paper variant) under this specification: its parts swapped."""
        parts = {part: swap(base, self) for part, swap in PART_SWAPS}
        return base.swap(f"{base.name}[{self.label}]", **parts)


def swap_plan_set(base: Variant, spec: Specification) -> object:
    return replace(base.plan_set, fix_rule=spec.fix_rule, max_extra_moves=spec.max_extra_moves)


def swap_physics(base: Variant, spec: Specification) -> object:
    """The symbolic variants take no physics; the others take the specification's."""
    if base.physics.engine is None:
        return base.physics
    stability = replace(base.physics.stability, threshold=spec.threshold)
    build = PHYSICS[spec.physics]
    return Physics(None, stability) if build is None else build(stability)


def swap_choice(base: Variant, spec: Specification) -> object:
    """The specification's rule at beta 1 and lapse 0 (the fit frees them if it says so)."""
    return RULES[spec.choice_rule]()


#: How a specification changes a paper variant: (part, the part it gets), applied in order.
PART_SWAPS: tuple[tuple[str, Callable[[Variant, Specification], object]], ...] = (
    ("plan_set", swap_plan_set),
    ("physics", swap_physics),
    ("choice", swap_choice),
)

#: The paper's own specification.
PAPER = Specification()


def meaningful(spec: Specification) -> bool:
    """False for a combination :data:`EXCLUDED` leaves out."""
    return spec.has_physics or spec.threshold == PAPER.threshold


def product() -> list[Specification]:
    """Every combination of options, meaningful or not."""
    return [Specification(*values) for values in itertools.product(*CHOICES.values())]


def grid(only: Mapping[str, Sequence[object]] | None = None) -> list[Specification]:
    """The meaningful specifications (optionally only those whose choices are among ``only``)."""
    specs = [s for s in product() if meaningful(s)]
    for name, allowed in (only or {}).items():
        if name not in CHOICES:
            raise CogmodelError(f"--only: unknown choice {name!r}; choices: {', '.join(CHOICES)}")
        bad = [v for v in allowed if v not in CHOICES[name]]
        if bad:
            raise CogmodelError(f"--only {name}: {bad} not among {CHOICES[name]}")
        specs = [s for s in specs if getattr(s, name) in allowed]
    return specs


def excluded() -> int:
    """How many combinations of the full product :func:`grid` leaves out."""
    return sum(not meaningful(s) for s in product())


#: A small subset for tests and CI: the paper's plan set at bound 0, both temperatures, no lapse,
#: with and without physics (the sum rule; the mean rule at beta fitted).
QUICK: tuple[Specification, ...] = (
    Specification(max_extra_moves=0, physics="none"),
    Specification(max_extra_moves=0, physics="dart"),
    Specification(max_extra_moves=0, physics="dart", temperature="fitted"),
    Specification(max_extra_moves=0, physics="none", temperature="fitted", choice_rule="mean"),
)


def select(
    only: Mapping[str, Sequence[object]] | None = None, quick: bool = False
) -> list[Specification]:
    """The specifications to run: the grid (or :data:`QUICK`), narrowed by ``only``."""
    specs = grid(only)
    if quick:
        chosen = set(specs)
        specs = [s for s in QUICK if s in chosen]
    if not specs:
        raise CogmodelError("no specification matches --only / --quick")
    return specs


@dataclass(frozen=True)
class Claim:
    """One of the paper's claims: variant ``a`` correlates better than ``b`` in experiment
    ``role`` (1 or 2; see :func:`experiment_roles`)."""

    name: str
    role: int
    a: str
    b: str


#: The paper's claims: Exp 2 (``mental``) for the efficiency and physics claims, Exp 1
#: (``physical``) for "physics is needed".
CLAIMS: tuple[Claim, ...] = (
    Claim("Exp 2: full-efficient > symbolic-efficient", 2, "full-efficient", "symbolic-efficient"),
    Claim("Exp 2: full-efficient > symbolic", 2, "full-efficient", "symbolic"),
    Claim("Exp 2: full-efficient > full", 2, "full-efficient", "full"),
    Claim(
        "Exp 1: physics needed (full-efficient > symbolic-efficient)",
        1,
        "full-efficient",
        "symbolic-efficient",
    ),
)
#: The paper's experiments by role.
PAPER_EXPERIMENTS = {1: "physical", 2: "mental"}


def experiment_roles(names: Sequence[str]) -> dict[int, str]:
    """Which experiment of the data plays Exp 1 and which Exp 2: the paper's names when the data
    has them, else the experiments in file order (a one-experiment file has only Exp 1)."""
    if set(PAPER_EXPERIMENTS.values()) <= set(names):
        return dict(PAPER_EXPERIMENTS)
    return {i + 1: name for i, name in enumerate(names[:2])}


def claim_p(comparison: Comparison) -> float:
    """The claim's bootstrap p: the one-sided p of the test centred at the observed difference
    (claims are directional: a above b; see :func:`cogmodel.fitting.bootstrap.difference_test`).
    Identical predictions are no test: NaN."""
    return float("nan") if comparison.identical else comparison.p_one_sided


CSV_COLUMNS = (
    *CHOICES,
    "specification",
    "variant",
    "experiment",
    "cv_r",
    "r",
    "beta",
    "lapse",
    "claim",
    "difference",
    "cv_difference",
    "p",
)
CSV = "specifications.csv"
MARKDOWN = "specifications.md"
SUMMARY = "specifications.json"
FIGURE = "fig_specifications.png"


@dataclass(frozen=True)
class Estimate:
    """One variant under one specification on one experiment."""

    cv_r: float
    r: float
    beta: float
    lapse: float
    boot: BootstrapFit


@dataclass(frozen=True)
class ClaimResult:
    """A claim's test under one specification: the difference in r (a - b), in CV r, and p."""

    claim: Claim
    experiment: str
    spec: Specification
    difference: float
    cv_difference: float
    p: float
    #: The two variants predict alike here, on the data and on every resample: no test.
    identical: bool = False

    @property
    def alike(self) -> bool:
        """The two variants predict alike, or their r on the data differ by rounding only
        (:data:`~cogmodel.fitting.bootstrap.R_TIE`): where both fits reach beta = 0 at one
        lapse, the difference is about 1e-16, and its sign, which moved across CPUs, is no
        evidence either way. No claim holds where the two are alike."""
        return self.identical or bool(abs(self.difference) <= R_TIE)

    @property
    def holds(self) -> bool:
        return not self.alike and bool(self.difference > 0)


@dataclass(frozen=True, eq=False)
class Multiverse:
    """Every specification's estimates and claim tests, and how the run went."""

    specifications: tuple[Specification, ...]
    estimates: dict[tuple[Specification, str, str], Estimate]
    claims: tuple[ClaimResult, ...]
    run: ModelRun
    n_samples: int
    seed: int
    seconds: dict[str, float]
    #: :func:`inputs_key` of the problems and data it was computed from.
    inputs: str = ""

    def rows(self) -> list[dict[str, object]]:
        """specifications.csv: one row per specification, variant and experiment; a claim's
        difference and p sit on the row of its variant b."""
        by_row = {(c.spec, c.claim.b, c.experiment): c for c in self.claims}
        out = []
        for (spec, variant, exp), e in self.estimates.items():
            c = by_row.get((spec, variant, exp))
            out.append(
                asdict(spec)
                | {"threshold": spec.threshold if spec.has_physics else ""}
                | {
                    "specification": spec.label,
                    "variant": variant,
                    "experiment": exp,
                    "cv_r": e.cv_r,
                    "r": e.r,
                    "beta": e.beta,
                    "lapse": e.lapse,
                    "claim": "" if c is None else c.claim.name,
                    "difference": "" if c is None else c.difference,
                    "cv_difference": "" if c is None else c.cv_difference,
                    "p": "" if c is None else c.p,
                }
            )
        return out

    def by_choice(self) -> list[tuple[str, object, dict[str, tuple[int, int, int]]]]:
        """Which choices a claim hinges on: per option of every open choice that the run
        varied, and per claim, (holds, specifications, predict alike) over the specifications
        with that option (a threshold is counted only with physics: never read without)."""
        out = []
        for name, options in CHOICES.items():
            ran = [o for o in options if any(_shows(s, name, o) for s in self.specifications)]
            if len(ran) < 2:
                continue
            for option in ran:
                cells = {}
                for claim in CLAIMS:
                    mine = [
                        c for c in self.claims if c.claim == claim and _shows(c.spec, name, option)
                    ]
                    if mine:
                        k = sum(c.holds for c in mine)
                        cells[claim.name] = (k, len(mine), sum(c.alike for c in mine))
                out.append((name, option, cells))
        return out

    def sentences(self) -> list[str]:
        """One sentence per claim: in how many specifications it holds, and at p < .05."""
        out = []
        for claim in CLAIMS:
            mine = [c for c in self.claims if c.claim == claim]
            if not mine:
                continue
            k = sum(c.holds for c in mine)
            m = sum(c.holds and c.p < 0.05 for c in mine)
            ties = sum(c.alike for c in mine)
            exp = mine[0].experiment
            same = f"; in {ties} the two predict alike" if ties else ""
            out.append(
                f"{claim.name} (`{exp}`): holds in {k} of {len(mine)} specifications "
                f"(p < .05 in {m}{same})."
            )
        return out


@one_blas_thread()
def _estimate(
    samples: Resamples, work: tuple[Predictions, Observations, tuple[str, ...]]
) -> Estimate:
    """The fit, cross-validation and bootstrap of one (predictions, observations, free set), in
    a process of :func:`~cogmodel.processes.cached_or_computed`."""
    predictions, observations, free = work
    spec = make_spec(predictions, observations, free=free)
    f = fit(spec, intervals=False)
    return Estimate(
        cross_validate(spec).r, f.r, f.beta, f.params.get("lapse", 0.0), refit(spec, samples)
    )


def _paper_variants() -> list[Variant]:
    return [PRESETS[name] for name in PAPER_VARIANTS]


def run(
    problems: Sequence[Problem],
    data: pd.DataFrame,
    specifications: Sequence[Specification],
    *,
    n_samples: int = 1000,
    seed: int = 0,
    cache_dir: Path | str | None = None,
    n_jobs: int = 1,
    progress: bool = False,
) -> Multiverse:
    """Predict, fit, cross-validate and bootstrap every specification's four paper variants on
    every experiment of ``data`` (a :func:`~cogmodel.humandata.load_human_data` frame), and test
    the claims whose experiment is in it. One set of resamples serves every comparison."""
    if not specifications:
        raise CogmodelError("no specifications to run")
    t0 = time.perf_counter()
    c0 = time.process_time()
    per_spec = {s: {b.name: s.variant(b) for b in _paper_variants()} for s in specifications}
    # variants equal in every part (the symbolic ones across physics) are predicted once
    unique: dict[Variant, Variant] = {}
    for variants in per_spec.values():
        for v in variants.values():
            unique.setdefault(v, v)
    model = run_model(problems, list(unique.values()), cache_dir=cache_dir, n_jobs=n_jobs)
    t1 = time.perf_counter()
    exps: dict[str, Observations] = experiments(data)
    roles = experiment_roles(list(exps))
    samples = draw(exps, n_samples=n_samples, seed=seed)
    # the fits are cached by content too: a second run, or one with more specifications, fits
    # only what it has not fitted before, in up to n_jobs processes
    cache = Cache(Path(cache_dir)) if cache_dir else Cache()
    settings = (canonical(exps), n_samples, seed)
    code = fitting_code("cogmodel.multiverse")
    keys = dict.fromkeys(
        (v, s.free, exp) for s in specifications for v in per_spec[s].values() for exp in exps
    )
    stored = {
        (v, free, exp): content_key(
            "multiverse-estimate",
            (prediction_content(model.predictions[unique[v].name]), free, exp, settings),
            code,
        )
        for v, free, exp in keys
    }
    work = {key: (model.predictions[unique[key[0]].name], exps[key[2]], key[1]) for key in keys}
    estimates: dict[tuple[Specification, str, str], Estimate] = {}
    claims: list[ClaimResult] = []
    with one_blas_thread():  # the fits' tiny linear algebra (cogmodel.fitting.blas)
        # a spec is made where it is fitted, and dropped after, with the grids it caches (tens
        # of MB for a rating fit); here only to order the work by its start grid
        fitted = cached_or_computed(
            _estimate,
            samples,
            work,
            cache=cache,
            cache_keys=stored,
            size=lambda key: make_spec(*work[key][:2], free=key[1]).grid_size,
            n_jobs=n_jobs,
            desc="fits",
            progress=progress,
        )
        for s in specifications:
            for name, v in per_spec[s].items():
                for exp in exps:
                    estimates[s, name, exp] = fitted[v, s.free, exp]
            for claim in CLAIMS:
                if claim.role not in roles:
                    continue
                exp = roles[claim.role]
                a, b = estimates[s, claim.a, exp], estimates[s, claim.b, exp]
                test = compare(a.boot, b.boot, a.r, b.r)
                claims.append(
                    ClaimResult(
                        claim, exp, s, test.r_diff, a.cv_r - b.cv_r, claim_p(test), test.identical
                    )
                )
    t2 = time.perf_counter()
    seconds = {
        "predictions": t1 - t0,
        "fits": t2 - t1,
        "cpu (this process)": time.process_time() - c0,
    }
    return Multiverse(
        tuple(specifications),
        estimates,
        tuple(claims),
        model,
        n_samples,
        seed,
        seconds,
        inputs_key(problems, data),
    )


def inputs_key(problems: Sequence[Problem], data: pd.DataFrame) -> str:
    """What a curve is computed from: the problems, the data and the code behind the
    predictions, fits and claims. A report whose own key differs is looking at a stale curve."""
    code = rollout_code() + code_fingerprint(
        "cogmodel.model", "cogmodel.fitting", "cogmodel.multiverse"
    )
    table = {str(c): data[c].tolist() for c in data.columns}
    return content_key("multiverse-inputs", (tuple(problems), table), code)


def robustness(folder: Path | str, problems: Sequence[Problem], data: pd.DataFrame) -> list[str]:
    """The report summary's sentences on the claims' robustness, from the curve that
    ``cogmodel multiverse`` left in ``folder``; empty when there is none."""
    path = Path(folder) / SUMMARY
    if not path.exists():
        return []
    try:
        saved = json.loads(path.read_text())
        key, n, total = saved["inputs"], int(saved["specifications"]), int(saved["meaningful"])
        sentences = [str(x) for x in saved["sentences"]]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        return [f"Robustness: `{SUMMARY}` cannot be read ({exc}); run `make multiverse` again."]
    if key != inputs_key(problems, data):
        return [
            f"Robustness: the specification curve in `{MARKDOWN}` was computed from other "
            "problems, data or code than this report; run `make multiverse` again."
        ]
    part = "all" if n == total else f"{n} of the {total}"
    return [
        f"Robustness across the open modelling choices (`cogmodel multiverse`, {part} "
        f"specifications, `{MARKDOWN}`): " + " ".join(sentences)
    ]


def plan_counts(result: Multiverse) -> dict[str, int]:
    """Plans per plan set (fix rule, bound, which), summed over problems."""
    counts: dict[str, int] = {}
    for outcomes in result.run.outcomes.values():
        seen = set()
        for (ps, _), plans in outcomes.items():
            if ps in seen:
                continue
            seen.add(ps)
            key = f"{ps.which}, fix {ps.fix_rule}, bound {ps.max_extra_moves}"
            counts[key] = counts.get(key, 0) + len(plans)
    return dict(sorted(counts.items()))


def _format(value: float) -> str:
    return "n/a" if not np.isfinite(value) else f"{value:+.3f}"


def markdown(result: Multiverse, command: str = "") -> str:
    """specifications.md: the grid, one sentence per claim, how the run went, and every
    specification with its claims' differences and p."""
    n_product = len(product())
    lines = [
        "# Specification curve",
        "",
        "The paper's claims under every combination of the modelling choices it leaves open "
        "(Simonsohn, Simmons & Nelson 2020). Each specification's four paper variants are fitted "
        "to each experiment (beta = 1 and no lapse is the paper's formula, with nothing fitted), "
        "cross-validated (leave one problem out) and bootstrapped "
        f"({result.n_samples} paired resamples, seed {result.seed}); a claim holds when "
        f"full-efficient's r exceeds the other variant's by more than rounding ({R_TIE:g}), "
        "and p is the one-sided p of the bootstrap test centred at the observed difference.",
        "",
        "## Claims",
        "",
        *[f"- {s}" for s in result.sentences()],
        "",
        "## The grid",
        "",
        *[f"- `{name}`: {', '.join(map(str, opts))}" for name, opts in CHOICES.items()],
        "",
        f"The product has {n_product} combinations; {excluded()} are left out as meaningless:",
        *[f"- {what}: {why}." for what, why in EXCLUDED.items()],
        "",
        f"This run: {len(result.specifications)} of the {n_product - excluded()} meaningful "
        "specifications.",
        "",
        "## The run",
        "",
    ]
    if command:
        lines += [f"- command: `{command}`"]
    lines += [f"- plans ({k}): {n}" for k, n in plan_counts(result).items()]
    incomplete = result.run.incomplete_searches
    if incomplete:
        bounded = sorted(
            {
                f"problem {p} ({ps.which}, fix {ps.fix_rule}, bound {ps.max_extra_moves})"
                for p, ps in incomplete
            }
        )
        lines += [
            "- searches that ran out of the planner's budget (partial plan sets, kept and "
            f"bounded by the budget): {'; '.join(bounded)}"
        ]
    for name, ids in result.run.unsolved.items():
        lines += [f"- `{name}`: no surviving solution for problem(s) {', '.join(map(str, ids))}"]
    lines += ["", f"![specification curve]({FIGURE})", ""]
    lines += _by_choice_table(result)
    lines += ["## Every specification", ""]
    header = ["specification", *(c.name for c in CLAIMS)]
    lines += ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    by = {(c.spec, c.claim): c for c in result.claims}
    for s in result.specifications:
        cells = [f"`{s.label}`"]
        for claim in CLAIMS:
            c = by.get((s, claim))
            cells.append("" if c is None else f"{_format(c.difference)} (p {c.p:.3f})")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _by_choice_table(result: Multiverse) -> list[str]:
    """The "By choice" section: each claim's count of holding specifications per option of
    every choice the run varied (empty when it varied none)."""
    rows = result.by_choice()
    if not rows:
        return []
    names = [c.name for c in CLAIMS if any(c.name in cells for _, _, cells in rows)]
    lines = [
        "## By choice",
        "",
        "In how many of the specifications with each option a claim holds (in parentheses: "
        "those where the two variants predict alike, which never count as holding).",
        "",
        "| choice | " + " | ".join(names) + " |",
        "|" + "---|" * (len(names) + 1),
    ]
    for name, option, cells in rows:
        texts = []
        for claim in names:
            k, n, alike = cells.get(claim, (0, 0, 0))
            texts.append(f"{k} of {n}" + (f" ({alike})" if alike else "") if n else "")
        lines.append(f"| `{name}` = {option} | " + " | ".join(texts) + " |")
    return [*lines, ""]


def _shows(spec: Specification, name: str, option: object) -> bool:
    """Whether the figure marks ``option`` of choice ``name`` for ``spec`` (no threshold is
    marked without physics: it is never read)."""
    if name == "threshold" and not spec.has_physics:
        return False
    return getattr(spec, name) == option


def figure(result: Multiverse):  # -> matplotlib Figure
    """The specification curve per claim: sorted differences in r (black: p < .05) above the
    indicators of each specification's choices, as in Simonsohn et al. (2020), Fig. 2."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    claims = [c for c in CLAIMS if any(r.claim == c for r in result.claims)]
    options = [(name, opt) for name, opts in CHOICES.items() for opt in opts]
    fig, axes = plt.subplots(
        2,
        max(len(claims), 1),
        figsize=(4.2 * max(len(claims), 1), 7.5),
        gridspec_kw={"height_ratios": [1, 1.6]},
        squeeze=False,
        sharey="row",
    )
    for j, claim in enumerate(claims):
        mine = sorted(
            (r for r in result.claims if r.claim == claim),
            key=lambda r: (np.nan_to_num(r.difference, nan=-np.inf), r.spec.label),
        )
        x = np.arange(len(mine))
        d = np.array([r.difference for r in mine], dtype=float)
        sig = np.array([r.p < 0.05 for r in mine])
        top, bottom = axes[0, j], axes[1, j]
        top.axhline(0.0, color="grey", lw=0.8)
        # grey beneath black: hundreds of open circles overlapping read as filled ones
        top.scatter(x[~sig], d[~sig], s=8, color="0.65", lw=0, label="p ≥ .05")
        top.scatter(x[sig], d[sig], s=10, color="black", lw=0, label="p < .05")
        top.set_title(claim.name, fontsize=9)
        top.set_xticks([])
        if j == 0:
            top.set_ylabel("difference in r (a - b)")
            top.legend(fontsize=7, loc="upper left")
        for i, (name, opt) in enumerate(options):
            on = np.array([_shows(r.spec, name, opt) for r in mine], dtype=bool)
            bottom.scatter(x[on], np.full(on.sum(), i), s=25, lw=0.8, color="black", marker="|")
        bottom.set_yticks(range(len(options)), [f"{n} = {o}" for n, o in options], fontsize=7)
        bottom.set_xlabel("specifications, sorted by the difference")
        bottom.set_xticks([])
    axes[1, 0].invert_yaxis()  # the rows shared: the first choice on top
    fig.tight_layout()
    return fig


def write(result: Multiverse, out: Path | str, command: str = "") -> list[Path]:
    """specifications.csv, specifications.md, specifications.json and the figure, in ``out``."""
    import matplotlib.pyplot as plt

    out = Path(out)
    written = [write_rows(out / CSV, CSV_COLUMNS, result.rows())]
    fig = figure(result)
    try:
        written.append(save_figure(fig, out / FIGURE))
    finally:
        plt.close(fig)
    written.append(atomic_write(out / MARKDOWN, markdown(result, command)))
    summary = {
        "inputs": result.inputs,
        "specifications": len(result.specifications),
        "meaningful": len(grid()),
        "command": command,
        "sentences": result.sentences(),
    }
    written.append(atomic_write(out / SUMMARY, json.dumps(summary, indent=1) + "\n"))
    return written
