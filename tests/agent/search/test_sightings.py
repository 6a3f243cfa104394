"""Sightings of one object merged, of distinct objects kept apart."""

import numpy as np

from heven.agent.search.sightings import Sighting, group, merge


def view(x, y, score=0.5, time=0.0, **attributes):
    return Sighting(np.array([x, y]), "wallet", attributes, score, time, 0.8)


def test_views_within_the_radius_form_one_group_and_others_their_own():
    a, b = view(1.0, 1.0, 0.9), view(1.1, 1.0, 0.8, 1.0)  # one object, two frames
    c = view(1.3, 1.0, 0.7, 1.0)  # another, 0.3 m from the first group's mean (1.05, 1.0)
    d = view(1.32, 1.02, 0.6, 2.0)
    groups = group([d, c, b, a], radius=0.15)
    assert [[v.score for v in g] for g in groups] == [[0.9, 0.8], [0.7, 0.6]]
    assert group([a, c], radius=0.5) == [[a, c]]


def test_merge_takes_each_attribute_by_majority_and_the_mean_position():
    merged = merge([view(1.0, 1.0, color="red"), view(1.2, 1.0, color="grey"), view(1.1, 1.3)])
    assert merged.attributes == {"color": "red"}  # a tie: the first seen
    merged = merge(
        [
            view(1.0, 1.0, color="red"),
            view(1.2, 1.0, color="grey", detail="zip"),
            view(1.1, 1.3, color="grey"),
        ]
    )
    assert merged.attributes == {"color": "grey", "detail": "zip"}
    assert np.allclose(merged.xy, [1.1, 1.1]) and np.isclose(merged.z, 0.8)


def test_two_views_of_one_frame_are_two_objects_however_near():
    # two cameras 0.12 m apart on a shelf, seen in two frames: each frame has both masks
    first = [view(7.13, 10.53, 0.9, 1.0), view(7.25, 10.55, 0.8, 1.0)]
    second = [view(7.24, 10.56, 0.9, 2.0), view(7.14, 10.52, 0.7, 2.0)]
    groups = group(first + second, radius=0.15)
    assert len(groups) == 2
    xs = sorted(round(float(np.mean([v.xy[0] for v in g])), 3) for g in groups)
    assert xs == [7.135, 7.245]
