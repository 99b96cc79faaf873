"""A new experiment end to end: a four-block problem file, a data file, and the full report.

    python analyses/new_experiment.py [--out DIR] [--variants NAME ...] [--samples N]

Writes ``DIR/four_blocks.toml`` (four problems with four blocks) and ``DIR/four_blocks.csv``
(MADE-UP numbers in the aggregated data layout of data/README.md, standing in for your own), then
runs ``cogmodel reproduce --problems ... --data ... --out DIR/report``. For your own study,
replace the two files and run that command. The default variants need no geometry (seconds);
``--variants full-efficient`` adds motion planning and physics (minutes).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from cogmodel.cli import main as cogmodel

BLOCK = '[blocks.{name}]\ncolour = "{colour}"\nsize = [0.10, 0.05, 0.05]\nmass = 0.05\n'
SPOTS = (-0.12, -0.04, 0.04, 0.12)
#: Configurations as {block: (spot index, level)}; level 0 stands on the table, 1 on a block.
CONFIGURATIONS = {
    0: {"R": (0, 0), "Y": (1, 0), "B": (2, 0), "G": (3, 0)},
    1: {"R": (1, 1), "Y": (1, 0), "B": (2, 0), "G": (3, 0)},
    2: {"R": (1, 1), "Y": (1, 0), "B": (2, 0), "G": (2, 1)},
    3: {"R": (3, 0), "Y": (2, 0), "B": (1, 0), "G": (0, 0)},
}
PROBLEMS = {1: (0, 1), 2: (1, 2), 3: (2, 3), 4: (3, 0)}
#: Made-up data: (problem, experiment, kind, value, n).
DATA = [
    (1, "lab", "binomial", 0.875, 8),
    (2, "lab", "binomial", 0.625, 8),
    (3, "lab", "binomial", 0.250, 8),
    (4, "lab", "binomial", 0.125, 8),
    (1, "online", "rating", 0.810, 25),
    (2, "online", "rating", 0.540, 25),
    (3, "online", "rating", 0.420, 25),
    (4, "online", "rating", 0.300, 25),
]


def problem_file() -> str:
    lines = [
        "format = 1",
        'name = "four_blocks"',
        'description = "example: four upright blocks, one or two stacked"',
        "",
        "[table]",
        f"spots = [{', '.join(f'{x:.4f}' for x in SPOTS)}]",
        "x_min = -0.30",
        "x_max = 0.30",
        "friction = 0.5",
        "",
    ]
    colours = {"R": "red", "Y": "yellow", "B": "blue", "G": "green"}
    lines += [BLOCK.format(name=n, colour=c) for n, c in colours.items()]
    for cid, poses in CONFIGURATIONS.items():
        lines += ["[[configurations]]", f"id = {cid}"]
        for name, (spot, level) in poses.items():
            z = 0.05 + 0.10 * level
            lines.append(
                f"poses.{name} = {{ x = {SPOTS[spot]:.4f}, z = {z:.4f}, angle_deg = 0.0 }}"
            )
        lines.append("")
    for pid, (initial, target) in PROBLEMS.items():
        lines += ["[[problems]]", f"id = {pid}", f"initial = {initial}", f"target = {target}", ""]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="new_experiment", help="folder for the files and report")
    parser.add_argument("--variants", nargs="+", default=["symbolic", "symbolic-efficient"])
    parser.add_argument("--samples", default="2000")
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    problems = out / "four_blocks.toml"
    problems.write_text(problem_file())
    data = out / "four_blocks.csv"
    rows = ["problem,experiment,kind,value,n"] + [",".join(map(str, r)) for r in DATA]
    data.write_text("\n".join(rows) + "\n")
    print(f"wrote {problems} and {data} (made-up data)")
    code = cogmodel(
        [
            "reproduce",
            "--problems",
            str(problems),
            "--data",
            str(data),
            "--out",
            str(out / "report"),
            "--samples",
            args.samples,
            "--variants",
            *args.variants,
        ]
    )
    raise SystemExit(code)


if __name__ == "__main__":
    main()
