"""ROS ``map_server`` occupancy maps (a YAML file naming a PGM or PNG image), read here and
nowhere else.

The YAML keys are those of ``map_server``: ``image`` (a path relative to the YAML file's
folder, or absolute), ``resolution`` (metres per pixel, > 0), ``origin`` (``[x, y, yaw]``:
the lower-left corner of the lower-left pixel, metres; a yaw other than 0 is not supported
yet), ``negate`` (0 or 1), ``occupied_thresh`` and ``free_thresh`` (in [0, 1], free below
occupied) and the optional ``mode`` (``trinary``, the default; ``scale`` and ``raw`` are read
as trinary from the same thresholds). Other keys are ignored, as ``map_server`` does.

A pixel of grey value x (0..255; colour pixels are the mean of their channels) has the
occupancy probability p = (255 - x) / 255, or x / 255 with ``negate: 1``; it is occupied if
p > occupied_thresh, free if p < free_thresh, unknown otherwise. A pixel of an image with an
alpha channel that is not fully opaque (alpha < 255) is unknown. Image row 0 is the top row:
cell (row, col) is the square [ox + col*res, ox + (col+1)*res] x [oy + (H-1-row)*res,
oy + (H-row)*res] (metres). Everything outside the image's extent is blocked.

Every defect raises `ScenarioError` with one line ``FILE: FIELD: what is wrong``.
"""

from __future__ import annotations

import enum
import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from archie_sim.errors import ScenarioError
from archie_sim.scenario.reader import finite_number, line, load_yaml, read_scenario_file

MAX_PIXELS = 100_000_000
MODES = ("trinary", "scale", "raw")
REQUIRED_KEYS = ("image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh")
UNKNOWN_AS = ("occupied", "free")


class Cell(enum.IntEnum):
    """The three states of a map cell, as stored in `RosMap.occupancy` (uint8)."""

    FREE = 0
    OCCUPIED = 1
    UNKNOWN = 2


@dataclass(frozen=True, eq=False)
class RosMap:
    """A read occupancy map. `occupancy` is a read-only ``(H, W)`` uint8 array of `Cell`
    values, row 0 at the top of the image; `resolution` is the side of a cell (metres);
    `origin` is ``(x, y)`` of the lower-left corner of the lower-left cell (metres); `source`
    is the YAML file and `image` the image file it names."""

    occupancy: np.ndarray
    resolution: float
    origin: tuple[float, float]
    source: str = ""
    image: str = ""
    thresholds: tuple[float, float] = field(default=(0.65, 0.196))  # (occupied, free)
    negate: bool = False
    mode: str = "trinary"

    @property
    def shape(self) -> tuple[int, int]:
        """``(H, W)``: rows and columns of cells."""
        return (int(self.occupancy.shape[0]), int(self.occupancy.shape[1]))

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """``(xmin, ymin, xmax, ymax)`` of the image in metres."""
        h, w = self.shape
        ox, oy = self.origin
        return (ox, oy, ox + w * self.resolution, oy + h * self.resolution)

    @property
    def unknown(self) -> np.ndarray:
        """Boolean ``(H, W)`` mask of the unknown cells."""
        return self.occupancy == Cell.UNKNOWN

    def occupied(self, unknown: str = "occupied") -> np.ndarray:
        """Boolean ``(H, W)`` array of the blocked cells; unknown cells count as occupied
        unless ``unknown='free'``."""
        if unknown not in UNKNOWN_AS:
            raise ValueError(f"unknown must be one of {UNKNOWN_AS}, got {unknown!r}")
        blocked = self.occupancy == Cell.OCCUPIED
        if unknown == "occupied":
            blocked = blocked | (self.occupancy == Cell.UNKNOWN)
        return blocked

    def cell_square(self, row: int, col: int) -> tuple[float, float, float, float]:
        """The square of cell (row, col) as ``(xmin, ymin, xmax, ymax)`` in metres."""
        h, _ = self.shape
        ox, oy = self.origin
        res = self.resolution
        return (ox + col * res, oy + (h - 1 - row) * res, ox + (col + 1) * res, oy + (h - row) * res)

    def cell_center(self, row: int, col: int) -> tuple[float, float]:
        """The centre of cell (row, col), metres."""
        x0, y0, x1, y1 = self.cell_square(row, col)
        return ((x0 + x1) / 2.0, (y0 + y1) / 2.0)

    def cell_at(self, x: float, y: float) -> tuple[int, int] | None:
        """The cell ``(row, col)`` holding the point (x, y) (metres), or None outside the
        image. Cells are half-open: [xmin, xmax) x [ymin, ymax)."""
        h, w = self.shape
        ox, oy = self.origin
        col = math.floor((x - ox) / self.resolution)
        k = math.floor((y - oy) / self.resolution)
        if not (0 <= col < w and 0 <= k < h):
            return None
        return (h - 1 - k, col)

    def contains(self, x: float, y: float) -> bool:
        """True when (x, y) lies inside the image's extent (boundary included)."""
        xmin, ymin, xmax, ymax = self.extent
        return xmin <= x <= xmax and ymin <= y <= ymax


def _fail(source: str, where: str, what: str):
    raise ScenarioError(line(source, where, what))


def _number(source: str, where: str, value) -> float:
    number, problem = finite_number(value)
    if problem:
        _fail(source, where, problem)
    return number


def _read_yaml(path: Path) -> dict:
    source = str(path)
    data = load_yaml(read_scenario_file(path, "map YAML file"), source)  # bounded, as a scenario file
    if not isinstance(data, dict):
        _fail(source, "(top level)", f"expected a mapping of map_server keys, got {type(data).__name__}")
    return data


def _grey_and_alpha(im, source: str) -> tuple[np.ndarray, np.ndarray | None, float]:
    """(grey values as float, alpha or None, full scale) of a decoded Pillow image."""
    mode = im.mode
    if mode in ("I;16", "I;16B", "I;16L", "I;16N"):
        return np.asarray(im, dtype=np.float64), None, 65535.0
    if mode == "I":
        # Pillow opens 16-bit PNGs as 32-bit integers holding 0..65535
        return np.asarray(im, dtype=np.float64), None, 65535.0
    if mode == "P":
        im = im.convert("RGBA" if "transparency" in im.info else "RGB")
        mode = im.mode
    if mode == "PA":
        im = im.convert("RGBA")
        mode = im.mode
    if mode == "1":
        im = im.convert("L")
        mode = "L"
    if mode == "L":
        return np.asarray(im, dtype=np.float64), None, 255.0
    if mode == "LA":
        arr = np.asarray(im, dtype=np.float64)
        return arr[..., 0], arr[..., 1], 255.0
    if mode == "RGB":
        return np.asarray(im, dtype=np.float64).mean(axis=2), None, 255.0
    if mode == "RGBA":
        arr = np.asarray(im, dtype=np.float64)
        return arr[..., :3].mean(axis=2), arr[..., 3], 255.0
    _fail(source, "image", f"unsupported image mode {mode!r} (use a grey, RGB or RGBA PGM/PNG)")
    raise AssertionError  # unreachable


def classify(
    grey: np.ndarray, alpha: np.ndarray | None, full: float, negate: bool, occupied_thresh: float, free_thresh: float
) -> np.ndarray:
    """The `Cell` array of grey values (0..full) with an optional alpha channel (0..full),
    by ``map_server``'s trinary rule."""
    p = grey / full if negate else (full - grey) / full
    out = np.full(grey.shape, Cell.UNKNOWN, dtype=np.uint8)
    out[p > occupied_thresh] = Cell.OCCUPIED
    out[p < free_thresh] = Cell.FREE
    if alpha is not None:
        out[alpha < full] = Cell.UNKNOWN
    return out


def load_ros_map(path) -> RosMap:
    """Read and validate a ``map_server`` YAML file and its image."""
    from PIL import Image, UnidentifiedImageError

    path = Path(path)
    source = str(path)
    data = _read_yaml(path)
    for key in REQUIRED_KEYS:
        if key not in data:
            _fail(source, key, "missing required key")
    image_name = data["image"]
    if not isinstance(image_name, str) or not image_name.strip():
        _fail(source, "image", f"expected the image's file name, got {image_name!r}")
    resolution = _number(source, "resolution", data["resolution"])
    if resolution <= 0:
        _fail(source, "resolution", f"must be positive (metres per pixel), got {resolution!r}")
    origin = data["origin"]
    if not isinstance(origin, (list, tuple)) or len(origin) != 3:
        _fail(source, "origin", f"expected a list [x, y, yaw] of 3 numbers, got {origin!r}")
    ox, oy, yaw = (_number(source, f"origin[{i}]", v) for i, v in enumerate(origin))
    if yaw != 0:
        _fail(source, "origin[2]", f"a rotated map (yaw {yaw!r} rad) is not supported yet: yaw must be 0")
    negate = data["negate"]
    if negate not in (0, 1) or isinstance(negate, float):
        _fail(source, "negate", f"expected 0 or 1, got {negate!r}")
    occupied_thresh = _number(source, "occupied_thresh", data["occupied_thresh"])
    free_thresh = _number(source, "free_thresh", data["free_thresh"])
    for key, value in (("occupied_thresh", occupied_thresh), ("free_thresh", free_thresh)):
        if not 0.0 <= value <= 1.0:
            _fail(source, key, f"must lie in [0, 1], got {value!r}")
    if free_thresh >= occupied_thresh:
        _fail(source, "free_thresh", f"must be below occupied_thresh ({occupied_thresh!r}), got {free_thresh!r}")
    mode = data.get("mode", "trinary")
    if mode not in MODES:
        _fail(source, "mode", f"expected one of {', '.join(MODES)}, got {mode!r}")

    image_path = Path(image_name)
    if not image_path.is_absolute():
        image_path = path.parent / image_path
    if not image_path.is_file():
        what = "is a folder, not an image" if image_path.is_dir() else "no such file"
        _fail(source, "image", f"{image_name}: {what} (looked for {image_path})")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            with Image.open(image_path) as im:
                width, height = im.size  # from the header, before decoding
                if width * height > MAX_PIXELS:
                    _fail(
                        source,
                        "image",
                        f"{image_name}: {width} x {height} pixels is over the limit of "
                        f"{MAX_PIXELS // 1_000_000} megapixels",
                    )
                if width == 0 or height == 0:
                    _fail(source, "image", f"{image_name}: the image is empty ({width} x {height})")
                im.load()
                grey, alpha, full = _grey_and_alpha(im, source)
    except Image.DecompressionBombError:
        _fail(source, "image", f"{image_name}: the image is over the limit of {MAX_PIXELS // 1_000_000} megapixels")
    except (UnidentifiedImageError, OSError, ValueError, SyntaxError) as exc:
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        _fail(source, "image", f"{image_name}: cannot be read as an image: {reason}")
    occupancy = classify(grey, alpha, full, bool(negate), occupied_thresh, free_thresh)
    occupancy.setflags(write=False)
    return RosMap(
        occupancy=occupancy,
        resolution=resolution,
        origin=(ox, oy),
        source=source,
        image=str(image_path),
        thresholds=(occupied_thresh, free_thresh),
        negate=bool(negate),
        mode=mode,
    )
