"""The paper's problem set loads, chains, and its subtle configurations read as the photos."""

from __future__ import annotations

import math

import pytest

from cogmodel.physics import DART, PYMUNK, check_stability
from cogmodel.scene import load_problems, relations
from cogmodel.scene.model import DEFAULT_SIZE


@pytest.fixture(scope="module")
def ps():
    return load_problems()


def rests(ps, config: int, name: str) -> set[str]:
    return set(relations(ps.configuration(config)).rests_on(name))


def test_35_configurations_and_34_chained_problems(ps):
    assert [c.id for c in ps.configurations] == list(range(35))
    assert [p.id for p in ps.problems] == list(range(1, 35))
    for p in ps.problems:
        assert (p.initial.id, p.target.id) == (p.id - 1, p.id)


def test_blocks_are_the_papers(ps):
    for c in ps.configurations:
        assert sorted(c.names) == ["B", "R", "Y"]
        for b in c.blocks:
            assert b.size == DEFAULT_SIZE and b.mass == 0.05


def test_spot_spacing_is_the_measured_one(ps):
    spots = ps.configurations[0].table.spots
    assert spots[1] == 0.0 and spots[0] == -spots[2]
    assert 0.075 <= spots[2] <= 0.083  # 79 +- 3 mm, problems/README.md


def test_leaning_block_rests_on_table_and_the_block_it_leans_on(ps):
    assert rests(ps, 4, "B") == {"table", "Y"}
    assert relations(ps.configuration(4)).orientation("B") == "tilted"
    assert rests(ps, 9, "Y") == {"table", "R"}
    assert rests(ps, 9, "B") == {"table", "R"}


def test_two_blocks_lean_on_each_other_in_7(ps):
    assert rests(ps, 7, "R") == {"table", "B"}
    assert rests(ps, 7, "B") == {"table", "R"}
    rel = relations(ps.configuration(7))
    assert rel.orientation("R") == rel.orientation("B") == "tilted"


def test_bridge_rests_on_both_supports(ps):
    assert rests(ps, 25, "B") == {"Y", "R"}
    assert relations(ps.configuration(25)).orientation("B") == "lying"


@pytest.mark.parametrize(
    ("config", "lying", "support", "top"), [(11, "B", "R", "Y"), (33, "Y", "B", "R")]
)
def test_counterweight(ps, config, lying, support, top):
    scene = ps.configuration(config)
    assert rests(ps, config, lying) == {support}
    assert rests(ps, config, top) == {lying}
    # The lying block's centre sticks out past its support's top face...
    overhang = abs(scene.block(lying).pose.x - scene.block(support).pose.x)
    assert overhang > scene.block(support).width / 2
    # ...but with the top block on it, the pair's centre of mass is over the support.
    pair = (scene.block(lying).pose.x + scene.block(top).pose.x) / 2
    assert abs(pair - scene.block(support).pose.x) < scene.block(support).width / 2


def test_tower_moves_to_another_spot_in_16(ps):
    before, after = ps.configuration(15).block("R"), ps.configuration(16).block("R")
    spots = ps.configuration(16).table.spots
    assert abs(after.pose.x - spots[2]) < 1e-9
    assert abs(after.pose.x - before.pose.x) > 0.05
    for c in (15, 16):
        assert rests(ps, c, "Y") == {"R"} and rests(ps, c, "B") == {"Y"}


#: Configurations whose table blocks the photos show off the spots (problems/README.md).
OFF_SPOT = {15: {"R"}, 24: {"Y"}, 25: {"Y", "R"}}


def test_blocks_on_the_table_are_centred_on_a_spot(ps):
    for c in ps.configurations:
        rel = relations(c)
        for b in c.blocks:
            if rel.rests_on(b.name) != ("table",) or b.name in OFF_SPOT.get(c.id, set()):
                continue
            assert min(abs(b.pose.x - s) for s in c.table.spots) < 0.003, (c.id, b.name)


def test_contacts_are_exact(ps):
    for c in ps.configurations:
        rel = relations(c)
        for b in c.blocks:
            low = float(b.corners()[:, 1].min())
            assert low == pytest.approx(0.0, abs=1e-4) or low > 0.049
            for other in rel.rests_on(b.name):
                if other != "table":
                    assert abs(rel.contacts[(b.name, other)].gap) < 2e-4, (c.id, b.name, other)


def test_unmoved_blocks_keep_their_poses(ps):
    # Problem 14 moves only B; problem 4 only B; problem 25 moves Y and R into a bridge.
    for config, still in ((14, "RY"), (4, "RY"), (30, "B"), (11, "R")):
        for name in still:
            assert (
                ps.configuration(config).block(name).pose
                == ps.configuration(config - 1).block(name).pose
            )


def test_leaning_tilts_exceed_the_tipping_angle(ps):
    # A block tilted less than atan(w/h) about its base corner would stand back up.
    tipping = math.atan(0.05 / 0.10)
    for config, name in ((4, "B"), (7, "R"), (7, "B"), (9, "Y"), (9, "B")):
        angle = abs(ps.configuration(config).block(name).pose.angle)
        assert tipping < angle < math.radians(40)


@pytest.mark.parametrize("config", range(35))
def test_configuration_is_stable_in_dart(ps, config):
    r = check_stability(ps.configuration(config), engine=DART)
    assert r.stable, f"configuration {config}: energy {r.energy:.3g} J"


@pytest.mark.parametrize("config", range(35))
def test_configuration_is_stable_in_pymunk(ps, config):
    r = check_stability(ps.configuration(config), engine=PYMUNK)
    assert r.stable, f"configuration {config}: energy {r.energy:.3g} J"
