"""Measure the paper's 35 configurations from the problem photos and write problems/paper.toml.

Provenance script, not part of the package. Run from the repository root:

    python problems/measure/build_paper.py            # writes problems/paper.toml
    python problems/measure/build_paper.py --report   # also prints every measurement

Method (problems/README.md, "How the paper's set was measured"): each configuration is
written down as a structure (which block stands on which spot, rests on which block, leans on
which block); the photos supply only the free numbers of that structure (a block's offset on its
support, a leaning block's base position, off-spot table positions), measured by colour
segmentation. Poses are then computed so that every contact is exact.
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PIL import Image
from scipy import ndimage as ndi
from scipy.optimize import brentq

from cogmodel.scene import Block, Pose
from cogmodel.scene.planar import contact

PHOTOS = Path("/work/shared/reference/problems")
OUT = Path(__file__).resolve().parents[1] / "paper.toml"

H, W = 0.10, 0.05  # block height and width (m)
#: Image scale of the blocks' front faces (px per m) as a function of height z (m): the camera
#: looks down by about 20 degrees, so higher parts are nearer and larger. Fitted to the
#: half-maximum widths of upright table blocks near the optical axis (36.0-37.9 px for 5 cm at
#: z ~ 3.5 cm) and the lengths of lying blocks (69 px on the table; 73-75 px at z = 12.5-17.5 cm).
SCALE_0, SCALE_SLOPE = 723.0, 260.0
#: The green spot marks lie behind the blocks, so they look closer together (51.8 px apart); the
#: blocks' origin sits a few px off the marks' (-3 px early in the session, +2..+4 px later, as
#: the camera was nudged), so a photo without a block on a known spot takes the offset measured
#: in the three configurations before it.
MARK_SPACING_PX = 51.8


def scale(z: float) -> float:
    return SCALE_0 + SCALE_SLOPE * z


#: Spot spacing: mean centre distance of upright blocks standing on neighbouring spots (px),
#: over the eight photos with a block on every spot; see SPOT_PHOTOS and --report.
SPOT_PHOTOS = ((1, 0), (1, 1), (5, 1), (6, 1), (30, 1), (34, 1), (22, 0), (31, 0))


# --- pixels ---------------------------------------------------------------------------------


def photo(n: int) -> np.ndarray:
    return np.asarray(Image.open(PHOTOS / f"problem_{n:02d}.png")).astype(int)


def panels(im: np.ndarray) -> list[tuple[int, int]]:
    """Column ranges of the initial (left) and target (right) photo in a problem image."""
    colmean = im[80:].mean(axis=(0, 2))
    sep = 200 + int(np.argmin(colmean[200:260]))
    dark = colmean < 0.5 * np.median(colmean)
    s0 = sep
    while s0 > 0 and dark[s0 - 1]:
        s0 -= 1
    s1 = sep
    while s1 < len(dark) - 1 and dark[s1 + 1]:
        s1 += 1
    left = np.where(dark[:150])[0]
    right = np.where(dark[300:])[0] + 300
    l0 = int(left.max()) + 1 if len(left) else 0
    r1 = int(right.min()) if len(right) else im.shape[1]
    return [(l0, s0), (s1 + 1, r1)]


def colour_mask(im: np.ndarray, colour: str) -> np.ndarray:
    """Pixels of one block colour; navy blue is found as blue clearly above red and green."""
    r, g, b = im[..., 0], im[..., 1], im[..., 2]
    if colour == "R":
        return (r > 120) & (r - g > 80) & (r - b > 50)
    if colour == "Y":
        return (r > 150) & (g > 120) & (r - b > 80) & (g - b > 50)
    return (b - r > 12) & (b - g > 10) & (r < 110)


@dataclass(frozen=True)
class Blob:
    """One block's silhouette in one photo (panel pixel coordinates, y down)."""

    cx: float  # centre of the front face's bottom edge
    width: float  # length of that edge
    low_x: float  # x of the lowest pixels (a leaning block's pivot corner)
    tilt_deg: float  # principal-axis tilt of the long axis from vertical, + = top to -x
    edge_tilt_deg: (
        float  # tilt read off the slope of the bottom edge (leaning blocks), + = top to -x
    )

    @staticmethod
    def of(mask: np.ndarray) -> Blob:
        lab, n = ndi.label(mask)
        sizes = ndi.sum(mask, lab, range(1, n + 1))
        ys, xs = np.nonzero(lab == int(np.argmax(sizes)) + 1)
        rows = np.arange(ys.min(), ys.max() + 1)
        left = np.array([xs[ys == r].min() if (ys == r).any() else 0 for r in rows])
        right = np.array([xs[ys == r].max() + 1 if (ys == r).any() else 0 for r in rows])
        widths = right - left
        # The lowest full-width rows are the front face's bottom edge: top and side faces
        # (seen because the camera looks down and sideways) do not reach down there.
        full = rows[widths >= 0.85 * np.median(widths[widths > 0])][-6:-1]
        sel = np.isin(rows, full)
        lo, hi = float(np.median(left[sel])), float(np.median(right[sel]))
        cov = np.cov(np.vstack([xs, -ys]))
        _, vecs = np.linalg.eigh(cov)
        vx, vz = vecs[:, 1]
        if vz < 0:
            vx, vz = -vx, -vz
        tilt = math.degrees(math.atan2(-vx, vz))
        low = xs[ys >= ys.max() - 1].mean()
        return Blob((lo + hi) / 2, hi - lo, float(low), tilt, _edge_tilt(xs, ys))


#: The camera looks down by about 20 degrees: vertical lengths on the front faces read short.
FORESHORTENING = math.cos(math.radians(20.0))


def _edge_tilt(xs: np.ndarray, ys: np.ndarray) -> float:
    """Tilt from the bottom edge of a tilted front face: the lowest pixel of each column, from
    the lowest point (the base corner) along the gently rising side, over 20 px."""
    corner = xs[ys == ys.max()].mean()
    cols = np.arange(int(xs.min()), int(xs.max()) + 1)
    low = np.array([ys[xs == x].max() for x in cols])
    out = []
    for direction in (1, -1):
        sel = (direction * (cols - corner) >= 2) & (direction * (cols - corner) <= 20)
        if sel.sum() >= 8:
            slope = np.polyfit(cols[sel], -low[sel], 1)[0] / FORESHORTENING
            out.append((abs(slope), direction, slope))
    if not out:
        return 0.0
    # The bottom edge is the gentler of the two sides rising from the corner.
    _, direction, slope = min(out)
    return math.degrees(math.atan(slope))


def blobs(n: int, side: int) -> dict[str, Blob]:
    im = photo(n)
    c0, c1 = panels(im)[side]
    return {c: Blob.of(colour_mask(im[:, c0:c1], c)) for c in "RYB"}


def mark_origin(n: int, side: int) -> float | None:
    """The marks' x = 0 in a photo (px): mean over visible marks of their spot-corrected x."""
    im = photo(n)
    c0, c1 = panels(im)[side]
    sub = im[150:, c0:c1]
    green = (sub[..., 1] - sub[..., 0] > 25) & (sub[..., 1] > 60)
    lab, _ = ndi.label(green)
    estimates = []
    for i, sl in enumerate(ndi.find_objects(lab)):
        area = int((lab[sl] == i + 1).sum())
        if 15 <= area <= 45 and sl[0].stop - sl[0].start <= 8 and sl[1].stop - sl[1].start <= 14:
            x = float(np.nonzero(lab == i + 1)[1].mean())
            k = round((x - 100) / MARK_SPACING_PX)
            if abs(k) <= 1 and abs(x - 100 - k * MARK_SPACING_PX) < 12:
                estimates.append(x - k * MARK_SPACING_PX)
    return float(np.mean(estimates)) if estimates else None


# --- structure of each configuration --------------------------------------------------------
# ("spot", k): upright on spot k (-1, 0, 1); ("spot_lying", k): lying, centred on spot k;
# ("table",): upright on the table at its measured (off-spot) x;
# ("on", support, "upright" | "lying"): on the support's top face, offset measured;
# ("bridge", a, b): lying across the tops of a and b, offset from their midpoint measured;
# ("lean", support): tilted onto support, base corner on the table at its measured x, tilt
#   solved so the block touches the support; ("pair", other): two blocks leaning on each other,
#   both base corners measured, their top corners meeting (an inverted V);
# ("same",): did not move in the problem that produced this configuration.
SPEC: dict[int, dict[str, tuple]] = {
    0: {"B": ("spot", -1), "R": ("spot", 0), "Y": ("spot", 1)},
    1: {"B": ("same",), "Y": ("spot", 0), "R": ("spot", 1)},
    2: {"B": ("same",), "R": ("on", "B", "upright"), "Y": ("same",)},
    3: {"R": ("spot", -1), "B": ("on", "R", "upright"), "Y": ("same",)},
    4: {"R": ("same",), "Y": ("same",), "B": ("lean", "Y")},
    5: {"R": ("same",), "Y": ("same",), "B": ("spot", 1)},
    6: {"Y": ("spot", -1), "R": ("spot", 0), "B": ("same",)},
    7: {"Y": ("same",), "R": ("pair", "B"), "B": ("pair", "R")},
    8: {"Y": ("same",), "R": ("spot", 0), "B": ("spot", 1)},
    9: {"R": ("same",), "Y": ("lean", "R"), "B": ("lean", "R")},
    10: {"R": ("same",), "B": ("on", "R", "lying"), "Y": ("on", "B", "upright")},
    11: {"R": ("same",), "B": ("on", "R", "lying"), "Y": ("on", "B", "upright")},
    12: {"R": ("same",), "Y": ("on", "R", "lying"), "B": ("on", "Y", "upright")},
    13: {"R": ("same",), "Y": ("on", "R", "lying"), "B": ("on", "Y", "upright")},
    14: {"R": ("same",), "Y": ("same",), "B": ("on", "Y", "upright")},
    15: {"R": ("table",), "Y": ("on", "R", "upright"), "B": ("on", "Y", "upright")},
    16: {"R": ("spot", 1), "Y": ("on", "R", "upright"), "B": ("on", "Y", "upright")},
    17: {"R": ("same",), "B": ("on", "R", "upright"), "Y": ("on", "B", "upright")},
    18: {"Y": ("spot", 0), "B": ("on", "Y", "upright"), "R": ("on", "B", "upright")},
    19: {"Y": ("same",), "B": ("spot", -1), "R": ("on", "B", "upright")},
    20: {"Y": ("same",), "R": ("spot", -1), "B": ("on", "R", "upright")},
    21: {"R": ("same",), "Y": ("same",), "B": ("spot", 1)},
    22: {"R": ("same",), "Y": ("on", "R", "upright"), "B": ("on", "Y", "upright")},
    23: {"R": ("spot", 1), "B": ("on", "R", "upright"), "Y": ("on", "B", "upright")},
    24: {"R": ("same",), "B": ("on", "R", "lying"), "Y": ("table",)},
    25: {"Y": ("table",), "R": ("table",), "B": ("bridge", "Y", "R")},
    26: {"R": ("spot_lying", 0), "Y": ("on", "R", "lying"), "B": ("on", "Y", "upright")},
    27: {"R": ("same",), "B": ("on", "R", "upright"), "Y": ("on", "B", "lying")},
    28: {"B": ("spot", 0), "Y": ("on", "B", "lying"), "R": ("on", "Y", "lying")},
    29: {"B": ("same",), "Y": ("on", "B", "lying"), "R": ("on", "Y", "lying")},
    30: {"B": ("same",), "R": ("spot", -1), "Y": ("spot", 1)},
    31: {"B": ("same",), "R": ("on", "B", "lying"), "Y": ("on", "R", "upright")},
    32: {"B": ("same",), "Y": ("on", "B", "lying"), "R": ("on", "Y", "upright")},
    33: {"B": ("same",), "Y": ("on", "B", "lying"), "R": ("on", "Y", "upright")},
    34: {"B": ("same",), "Y": ("spot", -1), "R": ("spot", 1)},
}

NOTES: dict[int, str] = {
    4: "B leans on Y's right face; tilt from its base corner on the table",
    7: "R and B lean on each other, top corners meeting; tilt from their bottom edges",
    9: "Y leans on R's left face, B on R's right face; tilts from the base corners",
    11: "counterweight: B lies on R, its centre past R's right edge; Y on B's left end holds it",
    13: "Y lies on R offset to the left; B stands on Y's right end, over R",
    14: "as 13, B moved to the middle of Y",
    15: "the tower stands about 1 cm left of the middle spot (green marks)",
    16: "the whole tower moved to the right spot",
    24: "Y stands off-spot, about 1.7 cm right of the left spot",
    25: "bridge: B lies across Y and R, which stand between the spots",
    29: "offsets: Y lies right of B's axis, R left of Y's centre",
    33: "counterweight: Y lies on B, its centre past B's left edge; R on Y's right end holds it",
}


def views(c: int) -> list[tuple[int, int]]:
    """The photos of configuration c: target of problem c, initial of problem c + 1."""
    return [(n, side) for n, side in ((c, 1), (c + 1, 0)) if 1 <= n <= 34]


# --- geometry -------------------------------------------------------------------------------


def corners(pose: Pose) -> np.ndarray:
    return Block("b", "c", pose).corners()


def top_of(pose: Pose) -> float:
    return float(corners(pose)[:, 1].max())


def bottom_of(pose: Pose) -> float:
    return float(corners(pose)[:, 1].min())


def half_height(orient: str) -> float:
    return H / 2 if orient == "upright" else W / 2


def lean_pose(pivot_x: float, direction: int, tilt: float) -> Pose:
    """Pose of a block tilted by ``tilt`` (rad, > 0) towards ``direction`` (-1 = -x), standing
    on its bottom corner on that side at (pivot_x, 0)."""
    angle = tilt if direction < 0 else -tilt
    corner = np.array([direction * W / 2, -H / 2])
    c, s = math.cos(angle), math.sin(angle)
    offset = np.array([[c, -s], [s, c]]) @ corner
    return Pose(pivot_x - offset[0], -offset[1], angle)


def solve_lean(pivot_x: float, support: Pose) -> Pose:
    """Tilt a block about its base corner until it touches the support: exact contact."""
    direction = -1 if support.x < pivot_x else 1
    sup = corners(support)

    def gap(tilt: float) -> float:
        return contact(corners(lean_pose(pivot_x, direction, tilt)), sup).gap

    tilt = brentq(gap, math.radians(0.5), math.radians(70), xtol=1e-10)
    return lean_pose(pivot_x, direction, tilt)


def lean_pair(a: str, b: str, meas: list[dict[str, Blob]], pivot) -> dict[str, Pose]:
    """Two blocks leaning on each other (an inverted V), top corners meeting.

    Their base corners cannot both be read to better than ~2 px (3 mm), which at this geometry
    is the difference between leaning (tilt above atan(W/H) = 26.6 deg, centre of mass beyond
    the base corner) and standing back up. So the tilt is read off both blocks' bottom edges
    (mean of the two), the bases are placed symmetrically about their measured midpoint, and
    their separation 2 H sin(tilt) makes the top corners meet exactly.
    """
    left, right = sorted((a, b), key=pivot)
    tilt = math.radians(
        float(
            np.mean(
                [abs(m[left].edge_tilt_deg) for m in meas]
                + [abs(m[right].edge_tilt_deg) for m in meas]
            )
        )
    )
    mid = (pivot(left) + pivot(right)) / 2
    half = H * math.sin(tilt)
    return {left: lean_pose(mid - half, 1, tilt), right: lean_pose(mid + half, -1, tilt)}


# --- building poses -------------------------------------------------------------------------


def build(report: bool) -> tuple[tuple[float, ...], dict[int, dict[str, Pose]]]:
    spacing_px = []
    for n, side in SPOT_PHOTOS:
        b = blobs(n, side)
        xs = sorted(v.cx for v in b.values())
        spacing_px.append((xs[2] - xs[0]) / 2)
    s_px = float(np.mean(spacing_px))
    spacing = round(s_px / scale(0.0), 4)
    spots = (-spacing, 0.0, spacing)
    if report:
        print(
            f"spot spacing: {s_px:.1f} px (sd {np.std(spacing_px, ddof=1):.1f} px over "
            f"{len(spacing_px)} photos) = {spacing * 1000:.1f} mm"
        )

    configs: dict[int, dict[str, Pose]] = {}
    mark_offsets: dict[int, list[float]] = {}  # blocks' origin minus marks' origin, per config
    for c, spec in SPEC.items():
        meas = [blobs(n, side) for n, side in views(c)]
        poses: dict[str, Pose] = {}
        for name, kind in spec.items():
            if kind[0] == "same":
                poses[name] = configs[c - 1][name]
            elif kind[0] == "spot":
                poses[name] = Pose(spots[kind[1] + 1], H / 2, 0.0)
            elif kind[0] == "spot_lying":
                poses[name] = Pose(spots[kind[1] + 1], W / 2, math.pi / 2)
        # Each photo's origin (px of x = 0) from the blocks already placed on the table; where
        # none is, from the green spot marks.
        origins = []
        for m, (n, side) in zip(meas, views(c), strict=True):
            xs = [
                m[name].cx - p.x * scale(0.0)
                for name, p in poses.items()
                if math.isclose(p.z, half_height("upright" if p.angle == 0 else "lying"))
            ]
            mark = mark_origin(n, side)
            if xs:
                origins.append(float(np.mean(xs)))
                if mark is not None:
                    mark_offsets.setdefault(c, []).append(origins[-1] - mark)
            elif mark is not None:
                recent = [d for k in (c - 1, c - 2, c - 3) for d in mark_offsets.get(k, [])]
                origins.append(mark + float(np.median(recent)))
            else:
                origins.append(None)
        if None in origins:
            raise SystemExit(f"configuration {c}: a photo has no origin")

        def mean(values) -> float:
            return float(np.mean(list(values)))

        for name in _placement_order(spec):
            kind = spec[name]
            if name in poses:
                continue
            if kind[0] == "table":
                x = mean(m[name].cx - o for m, o in zip(meas, origins, strict=True)) / scale(0.0)
                poses[name] = Pose(x, H / 2, 0.0)
            elif kind[0] == "on":
                sup = poses[kind[1]]
                z_sup = bottom_of(sup)
                z = top_of(sup)
                dx = mean(
                    (m[name].cx - o) / scale(z) - (m[kind[1]].cx - o) / scale(z_sup)
                    for m, o in zip(meas, origins, strict=True)
                )
                angle = 0.0 if kind[2] == "upright" else math.pi / 2
                poses[name] = Pose(sup.x + dx, z + half_height(kind[2]), angle)
            elif kind[0] == "bridge":
                a, b = poses[kind[1]], poses[kind[2]]
                z = max(top_of(a), top_of(b))
                x = mean((m[name].cx - o) / scale(z) for m, o in zip(meas, origins, strict=True))
                poses[name] = Pose(x, z + W / 2, math.pi / 2)
            elif kind[0] in ("lean", "pair"):
                # Base corners on the table, measured from the photo's origin.
                def pivot(b: str, meas=meas, origins=origins) -> float:
                    return mean(m[b].low_x - o for m, o in zip(meas, origins, strict=True)) / scale(
                        0.0
                    )

                if kind[0] == "lean":
                    # Measured from the support's own centre in the same photo, so the origin's
                    # error (configuration 4: R and Y stand 50.5 px apart, not the spots' 57.2,
                    # which moved the origin 3.3 px) does not move the corner against its support.
                    sup = poses[kind[1]]
                    base = sup.x + mean(
                        (m[name].low_x - m[kind[1]].cx) / scale(0.0) for m in meas
                    )
                    poses[name] = solve_lean(base, sup)
                else:
                    poses.update(lean_pair(name, kind[1], meas, pivot))
            else:
                raise SystemExit(f"configuration {c}: unknown placement {kind}")
        configs[c] = {k: poses[k] for k in spec}
        if report:
            parts = []
            for name in spec:
                p = configs[c][name]
                pca = np.mean([m[name].tilt_deg for m in meas])
                parts.append(
                    f"{name}:{spec[name][0]} x={p.x * 1000:6.1f} z={p.z * 1000:6.1f} "
                    f"a={math.degrees(p.angle):6.2f} (photo tilt {pca:5.1f}, edge "
                    f"{np.mean([m[name].edge_tilt_deg for m in meas]):5.1f})"
                )
            org = ",".join("-" if o is None else f"{o:.1f}" for o in origins)
            off = ",".join(f"{d:+.1f}" for d in mark_offsets.get(c, []))
            print(f"config {c:2d} [origin px {org}; marks {off}]  " + "  ".join(parts))
    return spots, configs


def _placement_order(spec: dict[str, tuple]) -> list[str]:
    """Supports before what rests on them; a lean_pca block before the block leaning on it."""
    order: list[str] = []
    pending = dict(spec)
    while pending:
        for name, kind in list(pending.items()):
            deps = [d for d in kind[1:] if d in spec] if kind[0] in ("on", "bridge", "lean") else []
            if all(d in order for d in deps):
                order.append(name)
                del pending[name]
                break
        else:
            raise SystemExit(f"circular structure: {spec}")
    return order


# --- writing --------------------------------------------------------------------------------


def toml_text(spots: tuple[float, ...], configs: dict[int, dict[str, Pose]]) -> str:
    lines = [
        "# The 34 problems of Yildirim et al. (CogSci 2017), measured from the problem photos.",
        "# Written by problems/measure/build_paper.py; method and notes in problems/README.md.",
        "format = 1",
        'name = "paper"',
        'description = "Yildirim et al. 2017: 35 configurations of 3 blocks, 34 chained problems"',
        "",
        "[table]",
        f"spots = [{', '.join(f'{s:.4f}' for s in spots)}]",
        "x_min = -0.30",
        "x_max = 0.30",
        "friction = 0.5",
        "",
    ]
    for name, colour in (("R", "red"), ("Y", "yellow"), ("B", "blue")):
        lines += [
            f"[blocks.{name}]",
            f'colour = "{colour}"',
            "size = [0.10, 0.05, 0.05]",
            "mass = 0.05",
            "",
        ]
    for c, poses in configs.items():
        lines += ["[[configurations]]", f"id = {c}"]
        src = ", ".join(
            f"problem_{n:02d}.png {'initial' if s == 0 else 'target'}" for n, s in views(c)
        )
        lines.append(f'source = "{src}"')
        if c in NOTES:
            lines.append(f'note = "{NOTES[c]}"')
        for name in ("R", "Y", "B"):
            p = poses[name]
            deg = math.degrees(p.angle)
            lines.append(
                f"poses.{name} = {{ x = {p.x:.4f}, z = {p.z:.4f}, angle_deg = {deg:.2f} }}"
            )
        lines.append("")
    for n in range(1, 35):
        lines += ["[[problems]]", f"id = {n}", f"initial = {n - 1}", f"target = {n}", ""]
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--report", action="store_true")
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args()
    spots, configs = build(args.report)
    tmp = args.out.with_suffix(".tmp")
    tmp.write_text(toml_text(spots, configs))
    tmp.replace(args.out)
    print(f"wrote {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
