"""Support relations and pillars on hand-made objects (expectations worked out by hand)."""

import pytest
from tests.agent.sst.conftest import bedroom_and_office, entity

from heven.agent.sst.support import SupportConfig, group_pillars, support_parents, supports

CONFIG = SupportConfig()


def ids(entities, indices):
    return [entities[i].id for i in indices]


def test_hand_computed_support_relations_and_pillars():
    objects = bedroom_and_office()
    parents = support_parents(objects, CONFIG)
    by_id = {
        o.id: (objects[p].id if p is not None else None)
        for o, p in zip(objects, parents, strict=True)
    }
    assert by_id == {
        "object:1": None,
        "object:2": "object:1",  # book on the bed
        "object:3": "object:1",  # pillow on the bed
        "object:4": None,
        "object:5": "object:4",  # lamp on the night stand
        "object:6": None,
        "object:7": "object:6",  # bag on the desk
        "object:8": None,
        "object:9": "object:8",  # mug inside the shelf (containment)
        "object:10": None,
        "object:11": None,  # on the floor: anchored by the floor rule, not supported
        "object:12": None,
        "object:13": "object:2",  # phone on the book (the highest surface under it)
    }
    pillars, _ = group_pillars(objects, CONFIG)
    named = {objects[k].id: ids(objects, members) for k, members in pillars}
    assert named == {
        "object:1": ["object:2", "object:3", "object:13"],  # bottommost supporter: the bed
        "object:4": ["object:5"],
        "object:6": ["object:7"],
        "object:8": ["object:9"],
        "object:10": ["object:11"],  # backpack 0.05 m from the sofa: floor rule
        "object:12": [],  # lone shoe: a pillar of its own
    }


def test_height_and_footprint_tests():
    table = entity(1, "table", (0, 0, 0.375), (1.0, 1.0, 0.75))
    on_top = entity(2, "cup", (0.3, 0.3, 0.8), (0.1, 0.1, 0.1))
    floating = entity(3, "cup", (0.3, 0.3, 1.2), (0.1, 0.1, 0.1))
    overhanging = entity(4, "tray", (0.6, 0, 0.77), (0.6, 0.3, 0.04))  # 2/3 of it off the edge
    below = entity(5, "box", (0.0, 0.0, 0.1), (0.2, 0.2, 0.2))  # under the table
    assert supports(table, on_top, CONFIG)
    assert not supports(table, floating, CONFIG)
    assert not supports(table, overhanging, CONFIG)
    assert not supports(table, below, CONFIG)
    assert not supports(on_top, table, CONFIG)


def test_partial_supporter_box_still_supports_what_lies_on_its_unseen_part():
    seen_half = entity(1, "bed", (1.5, 0.0, 0.25), (1.0, 1.6, 0.5))  # true bed spans x 0-2
    pillow = entity(2, "pillow", (0.3, 0.0, 0.55), (0.4, 0.3, 0.1))  # on the unseen half
    assert support_parents([seen_half, pillow], CONFIG) == [None, 0]
    far = entity(3, "pillow", (-1.5, 0.0, 0.55), (0.4, 0.3, 0.1))  # 2.5 m away: not the bed's
    assert support_parents([seen_half, far], CONFIG) == [None, None]


def test_ties_go_to_the_largest_base_area():
    small = entity(1, "stool", (0.0, 0.0, 0.25), (0.5, 0.5, 0.5))
    large = entity(2, "table", (0.0, 0.0, 0.255), (1.2, 1.2, 0.51))
    plate = entity(3, "plate", (0.0, 0.0, 0.52), (0.2, 0.2, 0.02))
    assert support_parents([small, large, plate], CONFIG)[2] == 1


def test_a_mat_is_floor_not_a_supporter():
    mat = entity(1, "mat", (0, 0, 0.005), (1.0, 1.0, 0.01))
    shoe = entity(2, "shoe", (0, 0, 0.06), (0.25, 0.1, 0.1))
    assert not supports(mat, shoe, CONFIG)


def test_config_rejects_bad_thresholds():
    with pytest.raises(ValueError, match="support margins"):
        SupportConfig(footprint_fraction=0.0)


def test_a_tie_between_stacked_supporters_goes_to_the_one_on_top():
    cabinet = entity(1, "cabinet", (0, 0, 0.45), (1.2, 0.6, 0.9))
    counter = entity(2, "counter", (0, 0, 0.91), (1.2, 0.6, 0.02))  # a slab on the cabinet
    mug = entity(3, "mug", (0.2, 0, 0.97), (0.1, 0.1, 0.1))
    # the tops differ by 2 cm (a tie); the counter rests on the cabinet, the mug on the counter
    assert support_parents([cabinet, counter, mug], CONFIG) == [None, 0, 1]
    assert support_parents([counter, cabinet, mug], CONFIG) == [1, None, 0]


def test_a_partial_supporter_is_furniture_sized():
    counter = entity(1, "counter", (0, 0, 1.1), (1.2, 0.5, 0.02))  # its base was not seen
    shaker = entity(2, "pepper_shaker", (1.0, 0, 1.035), (0.06, 0.06, 0.11))
    stand = entity(3, "tv_stand", (0, 1.6, 0.52), (1.0, 0.4, 1.04))
    # the shaker's top is at the counter's bottom, 0.7 m away: not a supporter of a slab
    assert support_parents([counter, shaker], CONFIG) == [None, None]
    # furniture whose top matches is (a partial box of the counter's own base, say)
    assert support_parents([counter, shaker, stand], CONFIG)[0] == 2
