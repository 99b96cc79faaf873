"""Stability checks in both engines on hand-made scenes, and on the paper's configurations."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import pytest

from cogmodel.cli import main
from cogmodel.commands.stability import check_entry
from cogmodel.physics import DART, ENGINES, PYMUNK, Engine, StabilitySettings, check_stability
from cogmodel.physics.probes import (
    CANTILEVER,
    LEAN,
    LEANING,
    LIFTED,
    OVERHANG,
    PROBES,
    TOWER,
    UPRIGHT,
    H,
    W,
    scene,
    tilted_pose,
)
from cogmodel.scene import DEFAULT_PROBLEMS, Scene, load_problems

engines = pytest.mark.parametrize("engine", list(ENGINES.values()), ids=list(ENGINES))


def assert_stable(s: Scene, engine: Engine, **kw) -> None:
    r = check_stability(s, engine=engine, **kw)
    assert r.stable and r.energy < 0.01, (engine, r.energy)


def assert_unstable(s: Scene, engine: Engine, **kw) -> None:
    r = check_stability(s, engine=engine, **kw)
    assert not r.stable and r.energy > 0.1, (engine, r.energy)


@engines
@pytest.mark.parametrize("probe", PROBES, ids=lambda p: p.name)
def test_probes_get_their_verdicts(engine, probe):
    """Resting, toppling, overhanging, leaning, cantilevered and held scenes."""
    check = assert_stable if probe.stable else assert_unstable
    check(probe.scene, engine, held=probe.held)


@engines
def test_a_held_block_keeps_others_up(engine):
    assert_stable(scene(tilted_pose(LEAN), (0.2, H / 2, 0.0)), engine, held=frozenset("A"))
    assert_unstable(scene(tilted_pose(LEAN), (0.2, H / 2, 0.0)), engine)
    # Lifted in a hand with B on top: stable while held, both fall when let go.
    assert_stable(LIFTED, engine, held=frozenset("A"))
    assert_unstable(LIFTED, engine)
    # Leaning on a held block, then on nothing once it is taken away.
    assert_stable(LEANING, engine, held=frozenset("A"))
    assert_unstable(LEANING.without("A"), engine)


@engines
def test_held_blocks_do_not_move(engine):
    r = check_stability(OVERHANG, engine=engine, held=frozenset("B"))
    assert r.stable
    assert dict(r.final_poses)["B"] == pytest.approx(OVERHANG.block("B").pose, abs=1e-9)


@engines
def test_friction_is_the_tables(engine):
    slippery = replace(LEANING, table=replace(LEANING.table, friction=0.05))
    assert_unstable(slippery, engine)


@engines
def test_stable_poses_come_back_unchanged(engine):
    """The planar <-> engine pose mapping round-trips (including the leaning block's angle)."""
    r = check_stability(LEANING, engine=engine)
    for name, pose in r.final_poses:
        start = LEANING.block(name).pose
        assert (pose.x, pose.z, pose.angle) == pytest.approx(
            (start.x, start.z, start.angle), abs=2e-3
        )
    assert r.final_scene(LEANING).names == LEANING.names
    # Angles come back next to the input's, not folded into (-pi, pi].
    for angle in (-math.pi / 2, 3 * math.pi / 2):
        r = check_stability(scene((0.0, W / 2, angle)), engine=engine)
        assert dict(r.final_poses)["A"].angle == pytest.approx(angle, abs=1e-3)


@engines
def test_angle_sign_convention(engine):
    """A positive angle tips the top towards -x; such a block falls that way and ends at +pi/2."""
    left = check_stability(scene(tilted_pose(LEAN)), engine=engine, settle=True)
    pose = dict(left.final_poses)["A"]
    assert pose.x < -0.02 and pose.angle == pytest.approx(math.pi / 2, abs=0.05)
    right = check_stability(scene(tilted_pose(-LEAN)), engine=engine, settle=True)
    pose = dict(right.final_poses)["A"]
    assert pose.x > 0.02 and pose.angle == pytest.approx(-math.pi / 2, abs=0.05)


@engines
def test_settle_returns_rest_poses(engine):
    r = check_stability(OVERHANG, engine=engine, settle=True)
    assert not r.stable
    b = dict(r.final_poses)["B"]
    assert b.z == pytest.approx(W / 2, abs=0.003)  # B toppled off and lies on the table
    assert abs(math.remainder(b.angle, math.pi)) == pytest.approx(math.pi / 2, abs=0.05)
    # And the settled scene is itself at rest.
    assert check_stability(r.final_scene(OVERHANG), engine=engine).stable


@engines
def test_the_scene_after_a_fall_has_no_settling_drift(engine):
    """A plan goes on from the settled scene less the simulation's drift: the block that stayed
    keeps its exact pose, the one that fell lies exactly flat (issue 15: the drift's digits are
    chaotic, and a 1e-9 m shift of the scene flipped later grasp choices)."""
    r = check_stability(OVERHANG, engine=engine, settle=True)
    raw, settled = r.final_scene(OVERHANG), r.settled_scene(OVERHANG)
    a = OVERHANG.block("A").pose
    assert raw.block("A").pose != a  # the simulation moved it a little
    assert settled.block("A").pose == a
    b = settled.block("B").pose
    assert b.angle == pytest.approx(raw.block("B").pose.angle, abs=math.radians(1.0))
    assert b.angle == round(b.angle / (math.pi / 2)) * (math.pi / 2)
    assert (b.x, b.z) == (raw.block("B").pose.x, raw.block("B").pose.z)
    # A held block stays in the hand whatever the simulation says.
    assert r.settled_scene(OVERHANG, frozenset("B")).block("B").pose == OVERHANG.block("B").pose


@engines
def test_early_stop_keeps_the_verdict(engine):
    full = StabilitySettings(early_stop=False)
    for s in (TOWER, LEANING, OVERHANG, CANTILEVER.without("C")):
        fast = check_stability(s, engine=engine)
        slow = check_stability(s, engine=engine, settings=full)
        assert fast.stopped_early and not slow.stopped_early
        assert fast.stable == slow.stable
        assert fast.energy <= slow.energy + 1e-9


def test_engines_agree_on_the_size_of_a_fall():
    """Same block, same fall: the statistic differs little between 3D DART and 2D pymunk."""
    full = StabilitySettings(early_stop=False)
    energies = [check_stability(OVERHANG, engine=e, settings=full).energy for e in (DART, PYMUNK)]
    assert energies[0] > 0.3 and 0.75 < energies[0] / energies[1] < 1.33, energies


def test_reused_dart_worlds_give_the_same_result():
    fresh = replace(StabilitySettings(), reuse_worlds=False)
    check_stability(TOWER)  # leave state behind in the cached world of this signature
    for s in (OVERHANG, LEANING):
        a, b = check_stability(s), check_stability(s, settings=fresh)
        assert a.energy == pytest.approx(b.energy, rel=1e-6, abs=1e-12)
        assert a.final_poses == b.final_poses


def test_nothing_free_is_stable_without_simulating():
    r = check_stability(OVERHANG, held=frozenset("AB"))
    assert (
        r.stable
        and r.energy == 0.0
        and r.final_poses == tuple((b.name, b.pose) for b in OVERHANG.blocks)
    )


def test_bad_arguments():
    with pytest.raises(ValueError, match="no blocks"):
        check_stability(UPRIGHT, held=frozenset({"Z"}))
    with pytest.raises(ValueError, match="non-finite pose"):
        check_stability(scene((math.nan, H / 2, 0.0)))
    with pytest.raises(ValueError):
        StabilitySettings(burn_in=2.0)


def test_stability_command_json(tmp_path, capsys):
    path = tmp_path / "two.toml"
    path.write_text(
        "format = 1\n[blocks.R]\ncolour = 'red'\n[blocks.B]\ncolour = 'blue'\n"
        "[[configurations]]\nid = 1\nposes.R = {x = 0, z = 0.05}\nposes.B = {x = 0, z = 0.15}\n"
        "[[configurations]]\nid = 2\nposes.R = {x = 0, z = 0.05}\nposes.B = {x = 0.03, z = 0.15}\n"
    )
    code = main(["stability", "--problems", str(path), "--json"])
    out = json.loads(capsys.readouterr().out)
    assert code == 1  # configuration 2 falls
    assert [e["id"] for e in out] == [1, 2]
    assert out[0]["dart"]["stable"] and out[0]["pymunk"]["stable"]
    assert not out[1]["dart"]["stable"] and out[1]["pymunk"]["energy"] > 0.1
    assert main(["stability", "--problems", str(path), "--engine", "dart"]) == 1
    assert "UNSTABLE" in capsys.readouterr().out


def test_a_failed_check_is_reported_in_its_entry():
    entry = check_entry(scene((math.nan, H / 2, 0.0), id="bad"), tuple(ENGINES.values()))
    assert entry["id"] == "bad"
    assert all("non-finite pose" in entry[e]["error"] for e in ENGINES)


@pytest.mark.skipif(not DEFAULT_PROBLEMS.exists(), reason="problems/paper.toml not written yet")
@engines
def test_all_paper_configurations_are_stable(engine):
    unstable = {
        c.id: round(r.energy, 4)
        for c in load_problems().configurations
        if not (r := check_stability(c, engine=engine)).stable
    }
    assert not unstable, f"{engine}: unstable configurations (id: energy J): {unstable}"
