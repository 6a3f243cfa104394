import numpy as np
import pytest
from matplotlib.image import imread

from heven.core import InputError
from heven.world.render import RenderConfig, render_scene
from heven.world.scene import parse_scene

CONFIG = RenderConfig(width_px=800, height_px=600, dpi=100)

SCENE = parse_scene(
    {
        "id": "render-test",
        "rooms": [{"id": "r0", "type": "kitchen", "polygon": [[0, 0], [4, 0], [4, 3], [0, 3]]}],
        "walls": [{"id": "w0", "a": [0, 0], "b": [4, 0]}, {"id": "w1", "a": [4, 0], "b": [4, 3]}],
        "doors": [{"id": "d0", "rooms": ["r0", "outside"], "center": [2, 3], "width": 0.9}],
        "furniture": [
            {
                "id": "f0",
                "category": "dining_table",
                "box": {"center": [1, 2.2, 0.375], "size": [1.2, 0.8, 0.75], "yaw": 0.4},
                "surfaces": [{"name": "top", "z": 0.75}],
            }
        ],
        "objects": [
            {
                "id": "o0",
                "category": "keys",
                "box": {"center": [1, 2.2, 0.76], "size": [0.08, 0.05, 0.02]},
                "support": {"furniture": "f0"},
            },
            {"id": "o1", "category": "cup", "box": {"center": [3, 0.5, 0.05], "size": [0.1] * 3}},
        ],
    }
)


def _render(tmp_path, name, **kwargs) -> np.ndarray:
    path = tmp_path / name
    render_scene(SCENE, path, config=CONFIG, **kwargs)
    return imread(path)[:, :, :3]


def test_png_has_the_configured_size_and_leaves_no_temporary_file(tmp_path):
    image = _render(tmp_path, "scene.png", highlight="o0", title="a title")
    assert image.shape == (600, 800, 3)
    assert image.std() > 0.05  # not a blank canvas
    assert [p.name for p in tmp_path.iterdir()] == ["scene.png"]


def test_trajectory_changes_pixels_along_its_path(tmp_path):
    plain = _render(tmp_path, "plain.png")
    # A horizontal path through the middle of the room's extent (y = 1.5 of 0..3).
    path = np.array([[0.5, 1.5, 0.0], [2.0, 1.5, 0.0], [3.5, 1.5, 0.0]])
    drawn = _render(tmp_path, "path.png", trajectory=path)
    changed = np.any(np.abs(drawn - plain) > 0.1, axis=2)
    plot_area = changed[:, : int(0.75 * CONFIG.width_px)]  # left of the legend
    rows, cols = np.nonzero(plot_area)
    assert len(rows) > 200
    # The data's vertical middle sits midway between the axes' bottom (7 %) and top (94 %).
    expected_row = CONFIG.height_px * (1 - (0.07 + 0.94) / 2)
    assert abs(np.median(rows) - expected_row) < 0.03 * CONFIG.height_px
    assert np.ptp(cols) > 0.3 * CONFIG.width_px  # it runs across the room, not just a dot


@pytest.mark.parametrize("bad", [np.zeros((3,)), np.zeros((4, 5)), np.zeros((0, 2))])
def test_malformed_trajectory_is_an_input_error(tmp_path, bad):
    with pytest.raises(InputError, match="trajectory"):
        render_scene(SCENE, tmp_path / "x.png", trajectory=bad)


def test_unknown_highlight_is_an_input_error(tmp_path):
    with pytest.raises(InputError, match="no object 'nope'"):
        render_scene(SCENE, tmp_path / "x.png", highlight="nope")
