"""A simplified Archie: a ~1.5 m humanoid of primitives, generated as URDF for any hip length.

Conventions: metres, kilograms, radians; the robot's base axis is the vertical line through
the origin of the ``pelvis`` link; +x is the robot's forward direction, +y its left.

The model has two parts:

- A *planar base*: a world-anchored chain ``world -> base_x`` (prismatic along world x) ``->
  base_y`` (prismatic along world y) ``-> pelvis`` (continuous yaw about world z). The three
  joints are driven by velocity control with a finite force, so an obstacle really stops the
  robot. The chain's helper links are tiny and have no collision geometry.
- The *body*, fixed to ``pelvis``: pelvis (a sideways capsule whose width is exactly the hip
  length), two legs with feet, torso, two arms held against the body, neck and head.

Every width scales with the footprint radius ``hip_length / 2`` and every collision primitive
stays within that radius of the base axis (checked by `Body.max_radial_extent` when the URDF
is generated, and measured from the loaded model by the tests). Heights do not scale: the
robot is `HEIGHT` tall whatever its hip length.

A zero hip length (a point robot, valid in scenario files) cannot be built physically; the
model is then generated with `MIN_HIP_LENGTH` instead (see `physical_hip_length`), so its
footprint radius is ``max(hip_length / 2, MIN_HIP_LENGTH / 2)``.
"""

from __future__ import annotations

import hashlib
import math
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import quoteattr

DEFAULT_HIP_LENGTH = 0.3
MIN_HIP_LENGTH = 0.02
"""Smallest hip length that is built physically (metres): a 2 cm wide robot, 1.5 m tall."""
HEIGHT = 1.5
FOOT_CLEARANCE = 0.005
"""The feet hover this far above the ground (metres): the base is planar, nothing walks."""
ASSET_URDF = Path(__file__).parent / "assets" / "urdf" / "archie.urdf"
"""The committed default model (hip length 0.3 m), identical to `urdf_text(0.3)`."""

BASE_JOINTS = ("base_x_joint", "base_y_joint", "base_yaw_joint")
"""The actuated planar joints, in order: x (m), y (m), yaw (rad, counter-clockwise)."""


def physical_hip_length(hip_length: float) -> float:
    """The hip length the model is built with: `hip_length`, but at least `MIN_HIP_LENGTH`."""
    if not math.isfinite(hip_length) or hip_length < 0:
        raise ValueError(f"hip_length must be finite and not negative, got {hip_length!r}")
    return max(float(hip_length), MIN_HIP_LENGTH)


def physical_footprint_radius(hip_length: float) -> float:
    """Radius (m) around the base axis that contains all of the model's collision geometry."""
    return physical_hip_length(hip_length) / 2.0


# ---------------------------------------------------------------- primitives and inertia


@dataclass(frozen=True)
class Inertia:
    """Principal moments (kg m^2) about the primitive's centre, in its own frame."""

    ixx: float
    iyy: float
    izz: float


def box_inertia(mass: float, sx: float, sy: float, sz: float) -> Inertia:
    """Solid box of full side lengths sx, sy, sz."""
    return Inertia(
        mass * (sy * sy + sz * sz) / 12.0,
        mass * (sx * sx + sz * sz) / 12.0,
        mass * (sx * sx + sy * sy) / 12.0,
    )


def cylinder_inertia(mass: float, radius: float, length: float) -> Inertia:
    """Solid cylinder along its z axis."""
    side = mass * (3.0 * radius * radius + length * length) / 12.0
    return Inertia(side, side, mass * radius * radius / 2.0)


def sphere_inertia(mass: float, radius: float) -> Inertia:
    moment = 2.0 * mass * radius * radius / 5.0
    return Inertia(moment, moment, moment)


def capsule_inertia(mass: float, radius: float, length: float) -> Inertia:
    """Solid capsule along its z axis: a cylinder of `length` (between the hemisphere
    centres) capped by two hemispheres of `radius`; uniform density."""
    v_cyl = math.pi * radius * radius * length
    v_sph = 4.0 / 3.0 * math.pi * radius**3
    m_cyl = mass * v_cyl / (v_cyl + v_sph)
    m_sph = mass - m_cyl
    axial = m_cyl * radius * radius / 2.0 + m_sph * 2.0 * radius * radius / 5.0
    side = m_cyl * (length * length / 12.0 + radius * radius / 4.0) + m_sph * (
        2.0 * radius * radius / 5.0 + length * length / 4.0 + 3.0 * length * radius / 8.0
    )
    return Inertia(side, side, axial)


@dataclass(frozen=True)
class Part:
    """One rigid body part: a primitive placed in the pelvis frame.

    `kind` is ``box`` (size = full sides x, y, z), ``capsule`` or ``cylinder`` (size = radius,
    length; along the part's z axis, which is vertical unless `sideways`), or ``sphere``
    (size = radius). `xyz` is the part's centre relative to the base axis at ground level.
    """

    name: str
    kind: str
    size: tuple[float, ...]
    xyz: tuple[float, float, float]
    mass: float
    rgba: tuple[float, float, float, float]
    sideways: bool = False  # rotated so that its length runs along y (left-right)

    def inertia(self) -> Inertia:
        if self.kind == "box":
            return box_inertia(self.mass, *self.size)
        if self.kind == "capsule":
            return capsule_inertia(self.mass, *self.size)
        if self.kind == "cylinder":
            return cylinder_inertia(self.mass, *self.size)
        if self.kind == "sphere":
            return sphere_inertia(self.mass, *self.size)
        raise ValueError(f"unknown primitive {self.kind!r}")

    def max_radial_extent(self) -> float:
        """Largest horizontal distance (m) of any point of the primitive from the base axis."""
        x, y, _ = self.xyz
        if self.kind == "box":
            hx, hy = self.size[0] / 2.0, self.size[1] / 2.0
            return max(math.hypot(x + sx * hx, y + sy * hy) for sx in (-1, 1) for sy in (-1, 1))
        if self.kind == "sphere":
            return math.hypot(x, y) + self.size[0]
        radius, length = self.size
        if self.sideways:  # length along y
            if self.kind == "capsule":
                return max(math.hypot(x, y + s * length / 2.0) for s in (-1, 1)) + radius
            return max(math.hypot(x + sx * radius, y + sy * length / 2.0) for sx in (-1, 1) for sy in (-1, 1))
        return math.hypot(x, y) + radius


@dataclass(frozen=True)
class Body:
    """The humanoid body for one hip length: its parts, all fixed to the pelvis."""

    hip_length: float  # as asked (may be 0)
    parts: tuple[Part, ...]

    @property
    def footprint_radius(self) -> float:
        return physical_footprint_radius(self.hip_length)

    @property
    def mass(self) -> float:
        return sum(p.mass for p in self.parts)

    def max_radial_extent(self) -> float:
        return max(p.max_radial_extent() for p in self.parts)


SKIN = (0.93, 0.78, 0.65, 1.0)
SHIRT = (0.20, 0.45, 0.80, 1.0)
TROUSERS = (0.25, 0.25, 0.30, 1.0)
SHOES = (0.10, 0.10, 0.10, 1.0)


def body(hip_length: float = DEFAULT_HIP_LENGTH) -> Body:
    """The parts of a 1.5 m, about 45 kg humanoid whose pelvis is `hip_length` wide.

    Widths are fractions of the footprint radius f = hip_length / 2 (the largest part
    reaches 0.98 f: the arms); heights are fixed.
    """
    f = physical_footprint_radius(hip_length)
    z0 = FOOT_CLEARANCE
    foot_h = 0.05
    hip_z = 0.80
    leg_r = 0.30 * f
    leg_y = 0.45 * f
    leg_top = hip_z - 0.02
    leg_len = leg_top - (z0 + foot_h) - 2 * leg_r  # between the hemisphere centres
    pelvis_r = min(0.30 * f, 0.06)
    torso_bottom, torso_top = hip_z + 0.02, 1.28
    neck_r, neck_len = 0.25 * f, 0.06
    head_r = min(0.10, 0.65 * f)
    head_z = HEIGHT - head_r
    arm_r = 0.18 * f
    arm_y = 0.80 * f
    arm_bottom, arm_top = 0.74, 1.27
    arm_len = arm_top - arm_bottom - 2 * arm_r
    parts = [
        Part("pelvis", "capsule", (pelvis_r, 2 * f - 2 * pelvis_r), (0.0, 0.0, hip_z), 6.0, TROUSERS, sideways=True),
        Part(
            "torso",
            "box",
            (0.80 * f, 1.20 * f, torso_top - torso_bottom),
            (0.0, 0.0, (torso_bottom + torso_top) / 2),
            15.0,
            SHIRT,
        ),
        Part("neck", "cylinder", (neck_r, neck_len), (0.0, 0.0, torso_top + neck_len / 2), 1.0, SKIN),
        Part("head", "sphere", (head_r,), (0.0, 0.0, head_z), 4.0, SKIN),
    ]
    for side, sign in (("left", 1.0), ("right", -1.0)):
        parts += [
            Part(
                f"{side}_leg",
                "capsule",
                (leg_r, leg_len),
                (0.0, sign * leg_y, (z0 + foot_h + leg_top) / 2),
                6.0,
                TROUSERS,
            ),
            Part(
                f"{side}_foot",
                "box",
                (0.9 * f, 0.36 * f, foot_h),
                (0.15 * f, sign * leg_y, z0 + foot_h / 2),
                1.0,
                SHOES,
            ),
            Part(
                f"{side}_arm", "capsule", (arm_r, arm_len), (0.0, sign * arm_y, (arm_bottom + arm_top) / 2), 2.5, SKIN
            ),
        ]
    result = Body(hip_length=float(hip_length), parts=tuple(parts))
    extent = result.max_radial_extent()
    if extent > result.footprint_radius + 1e-12:  # a bug in the proportions above
        raise AssertionError(f"body reaches {extent:.6f} m from its axis, beyond {result.footprint_radius:.6f} m")
    return result


# ---------------------------------------------------------------- URDF text


def _f(value: float) -> str:
    return f"{value:.9g}"


def _geometry(part: Part) -> str:
    if part.kind == "box":
        return f'<box size="{" ".join(_f(v) for v in part.size)}"/>'
    if part.kind == "sphere":
        return f'<sphere radius="{_f(part.size[0])}"/>'
    radius, length = part.size
    return f'<{part.kind} radius="{_f(radius)}" length="{_f(length)}"/>'


def _link(part: Part, offset: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> str:
    """A URDF link holding `part`, centred at `offset` in the link frame. A sideways part is
    rotated by +pi/2 about x (its inertia is given in that rotated frame)."""
    inertia = part.inertia()
    rpy = f"{_f(math.pi / 2)} 0 0" if part.sideways else "0 0 0"
    xyz = " ".join(_f(v) for v in offset)
    geom = _geometry(part)
    rgba = " ".join(_f(v) for v in part.rgba)
    return f"""  <link name={quoteattr(part.name)}>
    <inertial>
      <origin xyz="{xyz}" rpy="{rpy}"/>
      <mass value="{_f(part.mass)}"/>
      <inertia ixx="{_f(inertia.ixx)}" ixy="0" ixz="0" iyy="{_f(inertia.iyy)}" iyz="0" izz="{_f(inertia.izz)}"/>
    </inertial>
    <visual>
      <origin xyz="{xyz}" rpy="{rpy}"/>
      <geometry>{geom}</geometry>
      <material name={quoteattr(part.name + "_colour")}><color rgba="{rgba}"/></material>
    </visual>
    <collision>
      <origin xyz="{xyz}" rpy="{rpy}"/>
      <geometry>{geom}</geometry>
    </collision>
  </link>
"""


def _helper_link(name: str) -> str:
    return f"""  <link name="{name}">
    <inertial>
      <mass value="0.01"/>
      <inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/>
    </inertial>
  </link>
"""


def urdf_text(hip_length: float = DEFAULT_HIP_LENGTH) -> str:
    """The URDF of Archie for `hip_length` (metres). Deterministic: same input, same text.

    The pelvis is the body root (fixed joints hang every other part from it, placed in the
    pelvis frame whose origin is on the base axis at ground level).
    """
    b = body(hip_length)
    pelvis, others = b.parts[0], b.parts[1:]
    out = [
        '<?xml version="1.0"?>\n',
        f"<!-- Simplified Archie, generated by archie_sim.sim.robot for hip_length={_f(b.hip_length)} m"
        f" (built with {_f(physical_hip_length(b.hip_length))} m); footprint radius {_f(b.footprint_radius)} m;"
        f" {_f(HEIGHT)} m tall, {_f(b.mass)} kg. Do not edit: regenerate. -->\n",
        '<robot name="archie">\n',
        '  <link name="world"/>\n',
        _helper_link("base_x"),
        _helper_link("base_y"),
    ]
    # The pelvis link's frame sits on the base axis at ground level; its primitive at hip height.
    out.append(_link(pelvis, offset=pelvis.xyz))
    for part in others:
        out.append(_link(part))
    # Planar chain. Limits on prismatic joints are wide; effort and velocity are set by the
    # controller (velocity control with a finite force), not here.
    out.append("""  <joint name="base_x_joint" type="prismatic">
    <parent link="world"/><child link="base_x"/>
    <origin xyz="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-1000" upper="1000" effort="1000" velocity="10"/>
  </joint>
  <joint name="base_y_joint" type="prismatic">
    <parent link="base_x"/><child link="base_y"/>
    <origin xyz="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-1000" upper="1000" effort="1000" velocity="10"/>
  </joint>
  <joint name="base_yaw_joint" type="continuous">
    <parent link="base_y"/><child link="pelvis"/>
    <origin xyz="0 0 0"/><axis xyz="0 0 1"/>
    <limit effort="1000" velocity="10"/>
  </joint>
""")
    for part in others:
        x, y, z = part.xyz
        out.append(
            f"""  <joint name="{part.name}_joint" type="fixed">
    <parent link="pelvis"/><child link="{part.name}"/>
    <origin xyz="{_f(x)} {_f(y)} {_f(z)}"/>
  </joint>
"""
        )
    out.append("</robot>\n")
    return "".join(out)


def cache_dir() -> Path:
    """Where generated URDFs are kept: ``$ARCHIE_SIM_CACHE`` or ``$XDG_CACHE_HOME/archie-sim``
    or ``~/.cache/archie-sim``, falling back to the system temp folder."""
    env = os.environ.get("ARCHIE_SIM_CACHE")
    if env:
        return Path(env) / "urdf"
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "archie-sim" / "urdf"


def urdf_path(hip_length: float = DEFAULT_HIP_LENGTH, directory: Path | None = None) -> Path:
    """Generate (once) the URDF for `hip_length` and return its path.

    The file name carries a hash of the text, so a changed generator never reuses a stale
    file; it is written atomically, so parallel processes may ask for the same size.
    """
    text = urdf_text(hip_length)
    digest = hashlib.sha256(text.encode()).hexdigest()[:12]
    candidates = (
        [directory]
        if directory is not None
        else [cache_dir(), Path(tempfile.gettempdir()) / f"archie-sim-{os.getuid()}"]
    )
    last_error: OSError | None = None
    for folder in candidates:
        path = Path(folder) / f"archie_{digest}.urdf"
        if path.exists() and path.read_text() == text:
            return path
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            with tempfile.NamedTemporaryFile("w", dir=path.parent, delete=False, suffix=".tmp") as handle:
                handle.write(text)
            os.replace(handle.name, path)
            return path
        except OSError as exc:  # read-only cache: try the next folder
            last_error = exc
    raise OSError(f"cannot write the generated URDF: {last_error}")


def write_default_asset(path: Path = ASSET_URDF) -> Path:
    """Regenerate the committed default model (``python -m archie_sim.sim.robot``)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(urdf_text(DEFAULT_HIP_LENGTH))
    return path


if __name__ == "__main__":
    print(write_default_asset())
