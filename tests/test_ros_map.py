"""Reading ROS map_server maps: each threshold rule, negate, colour, alpha, origin and cell
geometry, each bad input's one-line message, and the real Nav2 maps."""

from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from archie_sim.errors import ScenarioError
from archie_sim.scenario.ros_map import Cell, load_ros_map

DATA = Path(__file__).resolve().parent / "data" / "ros_maps"
# ../shared beside the checkout (/work/main), or beside the worktrees' folder (/work/wt/NAME)
_HERE = Path(__file__).resolve()
SHARED = next(
    (p / "shared" / "data" / "ros_maps" for p in _HERE.parents[2:4] if (p / "shared").is_dir()),
    _HERE.parents[2] / "shared" / "data" / "ros_maps",
)
F, O, U = Cell.FREE, Cell.OCCUPIED, Cell.UNKNOWN  # noqa: E741 - one letter each draws the test grids

BASE = {"resolution": 0.05, "origin": [0.0, 0.0, 0.0], "negate": 0, "occupied_thresh": 0.65, "free_thresh": 0.196}


def _yaml_text(fields: dict) -> str:
    lines = []
    for key, value in fields.items():
        lines.append(f"{key}: {value!r}" if not isinstance(value, list) else f"{key}: {value}")
    return "\n".join(lines) + "\n"


def write_map(folder: Path, pixels, name: str = "m", ext: str = "pgm", pil_mode: str | None = None, **fields) -> Path:
    """Write `pixels` (uint8 rows, top row first) as NAME.EXT and NAME.yaml naming it;
    `fields` override BASE (a value None drops the key)."""
    pixels = np.asarray(pixels, dtype=np.uint8)
    Image.fromarray(pixels, mode=pil_mode).save(folder / f"{name}.{ext}")
    data = {"image": f"{name}.{ext}", **BASE, **fields}
    data = {k: v for k, v in data.items() if v is not None}
    path = folder / f"{name}.yaml"
    path.write_text(_yaml_text(data).replace("'", ""))
    return path


def _error(path, capsys=None) -> str:
    with pytest.raises(ScenarioError) as info:
        load_ros_map(path)
    message = str(info.value)
    assert "\n" not in message
    return message


# ---------------------------------------------------------------- thresholds, negate, colour


def test_trinary_thresholds_are_strict(tmp_path):
    # p = (255 - x) / 255: 0 -> 1.0, 89 -> 0.651, 90 -> 0.647, 205 -> 0.19608, 206 -> 0.1922, 255 -> 0
    m = load_ros_map(write_map(tmp_path, [[0, 89, 90, 205, 206, 255]]))
    assert m.occupancy.tolist() == [[O, O, U, U, F, F]]


def test_a_probability_equal_to_a_threshold_is_unknown(tmp_path):
    # x = 51 gives p = 204/255 = 0.8 exactly; x = 204 gives p = 51/255 = 0.2 exactly
    m = load_ros_map(write_map(tmp_path, [[51, 50, 204, 205]], occupied_thresh=0.8, free_thresh=0.2))
    assert m.occupancy.tolist() == [[U, O, U, F]]


def test_negate_reads_white_as_occupied(tmp_path):
    # p = x / 255: 0 -> 0, 49 -> 0.1922, 50 -> 0.19608, 165 -> 0.647, 166 -> 0.651, 255 -> 1
    m = load_ros_map(write_map(tmp_path, [[0, 49, 50, 165, 166, 255]], negate=1))
    assert m.occupancy.tolist() == [[F, F, U, U, O, O]]
    assert m.negate is True


def test_scale_and_raw_modes_read_as_trinary(tmp_path):
    for mode in ("scale", "raw", "trinary"):
        m = load_ros_map(write_map(tmp_path, [[0, 128, 255]], name=mode, mode=mode))
        assert m.occupancy.tolist() == [[O, U, F]], mode


def test_colour_is_averaged_to_grey_not_luminance(tmp_path):
    # pure green: mean 85 -> p = 0.667 occupied (luminance 150 would give p = 0.41, unknown)
    # (0, 255, 255): mean 170 -> p = 0.333 unknown; white free
    pixels = np.array([[[0, 255, 0], [0, 255, 255], [255, 255, 255]]], dtype=np.uint8)
    m = load_ros_map(write_map(tmp_path, pixels, ext="png", pil_mode="RGB"))
    assert m.occupancy.tolist() == [[O, U, F]]


def test_alpha_makes_transparent_pixels_unknown(tmp_path):
    pixels = np.array([[[0, 0, 0, 255], [0, 0, 0, 254], [255, 255, 255, 0], [255, 255, 255, 255]]], dtype=np.uint8)
    m = load_ros_map(write_map(tmp_path, pixels, ext="png", pil_mode="RGBA"))
    assert m.occupancy.tolist() == [[O, U, U, F]]
    grey_alpha = np.array([[[0, 255], [0, 0], [255, 128], [255, 255]]], dtype=np.uint8)
    m = load_ros_map(write_map(tmp_path, grey_alpha, name="la", ext="png", pil_mode="LA"))
    assert m.occupancy.tolist() == [[O, U, U, F]]


def test_sixteen_bit_png_uses_its_full_scale(tmp_path):
    pixels = np.array([[0, 30000, 65535]], dtype=np.uint16)  # p = 1, 0.542, 0
    Image.fromarray(pixels).save(tmp_path / "deep.png")
    path = tmp_path / "deep.yaml"
    path.write_text(_yaml_text({"image": "deep.png", **BASE}))
    assert load_ros_map(path).occupancy.tolist() == [[O, U, F]]


def test_unknown_counts_as_occupied_unless_told_free(tmp_path):
    m = load_ros_map(write_map(tmp_path, [[0, 128, 255]]))
    assert m.occupied().tolist() == [[True, True, False]]
    assert m.occupied(unknown="free").tolist() == [[True, False, False]]
    assert m.unknown.tolist() == [[False, True, False]]
    with pytest.raises(ValueError):
        m.occupied(unknown="maybe")


# ---------------------------------------------------------------- origin and cell geometry


def test_row_zero_is_the_top_and_origin_the_lower_left_corner(tmp_path):
    # H = 2 rows, W = 3 columns; the top-left pixel black, the bottom-right grey
    pixels = [[0, 255, 255], [255, 255, 128]]
    m = load_ros_map(write_map(tmp_path, pixels, resolution=0.5, origin=[1.0, -2.0, 0.0]))
    assert m.shape == (2, 3)
    assert m.extent == (1.0, -2.0, 2.5, -1.0)
    assert m.occupancy[0, 0] == O and m.occupancy[1, 2] == U
    assert m.cell_square(0, 0) == (1.0, -1.5, 1.5, -1.0)  # top-left cell: upper row of the extent
    assert m.cell_square(1, 2) == (2.0, -2.0, 2.5, -1.5)  # bottom-right cell holds the origin's row
    assert m.cell_center(1, 0) == (1.25, -1.75)
    assert m.cell_at(1.25, -1.25) == (0, 0)
    assert m.cell_at(1.0, -2.0) == (1, 0)  # the origin is the lower-left corner of cell (H-1, 0)
    assert m.cell_at(2.49, -1.99) == (1, 2)
    assert m.cell_at(0.99, -1.5) is None and m.cell_at(2.5, -1.5) is None and m.cell_at(1.2, -1.0) is None
    assert m.contains(2.5, -1.0) and not m.contains(2.51, -1.0)


def test_cell_at_inverts_cell_square_everywhere(tmp_path):
    m = load_ros_map(write_map(tmp_path, np.full((7, 5), 255), resolution=0.1, origin=[-0.3, 0.7, 0]))
    for row in range(7):
        for col in range(5):
            x0, y0, x1, y1 = m.cell_square(row, col)
            assert x1 - x0 == pytest.approx(0.1) and y1 - y0 == pytest.approx(0.1)
            assert m.cell_at(*m.cell_center(row, col)) == (row, col)


def test_the_value_is_frozen(tmp_path):
    m = load_ros_map(write_map(tmp_path, [[0, 255]]))
    with pytest.raises(ValueError):
        m.occupancy[0, 0] = 0
    with pytest.raises(AttributeError):
        m.resolution = 1.0
    assert m.source == str(tmp_path / "m.yaml") and m.image == str(tmp_path / "m.pgm")


def test_image_path_is_relative_to_the_yaml_file(tmp_path):
    (tmp_path / "img").mkdir()
    Image.fromarray(np.zeros((1, 1), dtype=np.uint8)).save(tmp_path / "img" / "a.pgm")
    path = tmp_path / "a.yaml"
    path.write_text(_yaml_text({"image": "img/a.pgm", **BASE}))
    assert load_ros_map(path).occupancy.tolist() == [[O]]


# ---------------------------------------------------------------- bad input: one line each


@pytest.mark.parametrize("key", ["image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh"])
def test_missing_key(tmp_path, key):
    path = write_map(tmp_path, [[0]], **({"image": None} if key == "image" else {key: None}))
    assert _error(path) == f"{path}: {key}: missing required key"


@pytest.mark.parametrize(
    "fields, field, words",
    [
        ({"resolution": 0}, "resolution", "must be positive"),
        ({"resolution": -0.05}, "resolution", "must be positive"),
        ({"resolution": "fine"}, "resolution", "expected a number"),
        ({"origin": [0.0, 0.0, 0.5]}, "origin[2]", "yaw must be 0"),
        ({"origin": [0.0, 0.0]}, "origin", "[x, y, yaw]"),
        ({"occupied_thresh": 1.5}, "occupied_thresh", "must lie in [0, 1]"),
        ({"free_thresh": -0.1}, "free_thresh", "must lie in [0, 1]"),
        ({"free_thresh": 0.65}, "free_thresh", "must be below occupied_thresh"),
        ({"free_thresh": 0.7}, "free_thresh", "must be below occupied_thresh"),
        ({"negate": 2}, "negate", "expected 0 or 1"),
        ({"mode": "fancy"}, "mode", "expected one of trinary, scale, raw"),
    ],
)
def test_bad_field(tmp_path, fields, field, words):
    path = write_map(tmp_path, [[0]], **fields)
    message = _error(path)
    assert message.startswith(f"{path}: {field}: ") and words in message, message


def test_missing_image(tmp_path):
    path = tmp_path / "m.yaml"
    path.write_text(_yaml_text({"image": "nowhere.pgm", **BASE}))
    message = _error(path)
    assert message.startswith(f"{path}: image: nowhere.pgm: no such file")


def test_unreadable_image(tmp_path):
    (tmp_path / "junk.pgm").write_bytes(b"this is not an image\n")
    path = tmp_path / "m.yaml"
    path.write_text(_yaml_text({"image": "junk.pgm", **BASE}))
    assert _error(path).startswith(f"{path}: image: junk.pgm: cannot be read as an image")


def test_truncated_image(tmp_path):
    (tmp_path / "cut.pgm").write_bytes(b"P5\n4 4\n255\n\x00\x00")
    path = tmp_path / "m.yaml"
    path.write_text(_yaml_text({"image": "cut.pgm", **BASE}))
    assert _error(path).startswith(f"{path}: image: cut.pgm: cannot be read as an image")


@pytest.mark.parametrize("side", [10_001, 20_000])  # over 100 MP; over Pillow's own bomb limit
def test_image_over_100_megapixels_is_refused_from_its_header(tmp_path, side):
    (tmp_path / "huge.pgm").write_bytes(f"P5\n{side} {side}\n255\n".encode())  # header only: no pixel data
    path = tmp_path / "m.yaml"
    path.write_text(_yaml_text({"image": "huge.pgm", **BASE}))
    message = _error(path)
    assert message.startswith(f"{path}: image: huge.pgm: ") and "100 megapixels" in message, message


def test_missing_and_broken_yaml(tmp_path):
    assert _error(tmp_path / "none.yaml") == f"{tmp_path / 'none.yaml'}: (file): no such file"
    bad = tmp_path / "bad.yaml"
    bad.write_text("image: [unclosed\n")
    assert _error(bad).startswith(f"{bad}: line ")
    listy = tmp_path / "list.yaml"
    listy.write_text("- 1\n- 2\n")
    assert _error(listy).startswith(f"{listy}: (top level): expected a mapping")


# ---------------------------------------------------------------- real maps


def test_tb3_sandbox_as_map_server_reads_it():
    m = load_ros_map(DATA / "tb3_sandbox.yaml")
    assert m.shape == (384, 384) and m.resolution == 0.05 and m.origin == (-10.0, -10.0)
    # the PGM holds 0 (occupied), 205 (p = 0.196078 > free_thresh 0.196: unknown) and 254 (free)
    counts = np.bincount(m.occupancy.ravel(), minlength=3)
    assert counts.tolist() == [7903, 870, 138683]
    assert m.occupancy[0, 0] == U and m.occupancy[m.cell_at(0.0, 0.55)] == F


def test_depot_reads_its_grey_as_free():
    m = load_ros_map(DATA / "depot.yaml")
    assert m.shape == (307, 604) and m.extent[2] == pytest.approx(30.2) and m.extent[3] == pytest.approx(15.35)
    # free_thresh 0.25: the 205 pixels (p = 0.196) are free, so the map has no unknown cell
    assert np.bincount(m.occupancy.ravel(), minlength=3).tolist() == [179481, 5947, 0]


@pytest.mark.skipif(not SHARED.is_dir(), reason=f"the shared Nav2 maps are not at {SHARED}")
def test_the_three_shared_maps_load():
    counts = {}
    for name in ("tb3_sandbox", "depot", "100by100_10"):
        m = load_ros_map(SHARED / f"{name}.yaml")
        counts[name] = int(m.occupied().sum())
    assert counts == {"tb3_sandbox": 870 + 138683, "depot": 5947, "100by100_10": 413060}
