import math

import pytest

from heven.core import (
    SIZE_CLASSES,
    TARGET_CATEGORIES,
    InputError,
    VirtualClock,
    motion_steps,
    size_class,
)


def test_motion_steps_counts_primitives():
    assert motion_steps(0.25, 0.0) == pytest.approx(1.0)
    assert motion_steps(0.0, math.radians(30)) == pytest.approx(1.0)
    assert motion_steps(0.25, math.radians(30)) == pytest.approx(1.0)
    assert motion_steps(1.0, -math.radians(15)) == pytest.approx(4.0)


def test_ten_targets_in_three_size_classes():
    assert len(TARGET_CATEGORIES) == 10
    assert {size_class(c) for c in TARGET_CATEGORIES} == set(SIZE_CLASSES)
    assert size_class("keys") == "small" and size_class("backpack") == "large"
    with pytest.raises(InputError, match="unknown target category"):
        size_class("sofa")


def test_virtual_clock_moves_only_forward():
    clock = VirtualClock()
    assert clock.now() == 0.0
    assert clock.advance(0.05) == pytest.approx(0.05)
    with pytest.raises(ValueError):
        clock.advance(-1.0)
