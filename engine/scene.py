"""The scene document, version 1 (see docs/design.md, "The scene contract"): plain data validated in one place.

A scene is JSON turned into these pydantic models. Every check that can be made on the
document alone is made here, so that invalid input is refused before any computation
with a message that names the field (pydantic's ``loc`` for per-field checks; the path
written into the message for cross-references between fields).
"""

from __future__ import annotations

import datetime as dt
from typing import Annotated, Literal

import numpy as np
import shapely
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    FiniteFloat,
    ValidationError,
    field_validator,
    model_validator,
)
from pydantic_core import PydanticCustomError

from .errors import SceneError, format_path
from .geometry import planarity_deviation_m, plane_frame, polygon_area_m2
from .tolerances import TOL

COORDINATE_LIMIT_M = 1e6
Coordinate = Annotated[float, Field(ge=-COORDINATE_LIMIT_M, le=COORDINATE_LIMIT_M, allow_inf_nan=False)]
Vec3 = tuple[Coordinate, Coordinate, Coordinate]
Polygon3 = Annotated[
    list[Vec3], Field(min_length=3, description="Vertices [m], right-hand rule gives the front side.")
]
Name = Annotated[str, Field(min_length=1, max_length=200)]

# Finite ranges of physical quantities: wide enough for any building, narrow enough that
# every product and square the engine forms stays finite (results are always finite).
MAX_FLUX_LM = 1e10
"""Largest luminaire flux [lm] (a stadium floodlight is about 2e5 lm)."""
MAX_INTENSITY_CD = 1e10
"""Largest luminous intensity [cd]."""
MAX_ILLUMINANCE_LX = 1e6
"""Largest sky or sun illuminance [lx] (the solar constant is about 1.3e5 lx)."""
MIN_SKY_ILLUMINANCE_LX = 1e-3
"""Smallest horizontal sky illuminance [lx] (below starlight)."""
MAX_IRRADIANCE_W_M2 = 1e4
"""Largest weather-file irradiance [W/m²] (the solar constant is 1361 W/m²)."""
MIN_LENGTH_M = 1e-3
"""Smallest panel side, patch size, sensor spacing [m]."""
MAX_LENGTH_M = 2 * COORDINATE_LIMIT_M
"""Largest of those lengths [m]."""


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


def crosses_itself(v: np.ndarray) -> bool:
    """True when a (k, 3) polygon's edges cross, seen in its best-fit plane (principal axes,
    so a bow-tie, whose Newell normal vanishes, is judged too)."""
    c = v - v.mean(axis=0)
    _, sv, vt = np.linalg.svd(c, full_matrices=False)
    if not sv[1] > 0:  # collinear: zero area, said elsewhere
        return False
    ring = shapely.LinearRing(c @ vt[:2].T)
    return not ring.is_simple


def _check_polygon(vertices: list) -> list:
    v = np.asarray(vertices, dtype=float)
    if crosses_itself(v):
        raise ValueError("polygon crosses itself")
    area = polygon_area_m2(v)
    if area <= TOL.min_area_m2:
        raise ValueError(f"polygon has zero area ({area:.3g} m²)")
    dev = planarity_deviation_m(v)
    if dev > TOL.planarity_m:
        raise ValueError(
            f"polygon is not planar: a vertex lies {dev:.4g} m from its plane (tolerance {TOL.planarity_m} m)"
        )
    return vertices


def field_error(path: tuple, reason: str) -> PydanticCustomError:
    """An error about a field below the model being validated.

    ``path`` is relative to that model; it is kept in the error's ``ctx["path"]`` so the
    full location can be rebuilt (``load_scene`` and the service do).
    """
    return PydanticCustomError(
        "invalid_field",
        "{where}: {reason}",
        {"where": format_path(path), "reason": reason, "path": list(path)},
    )


def error_path(err: dict) -> tuple:
    """Full path of one pydantic error dict, including a ``field_error``'s own path."""
    loc = tuple(err.get("loc", ()))
    ctx = err.get("ctx") or {}
    return loc + tuple(ctx.get("path", ())) if err.get("type") == "invalid_field" else loc


def error_message(err: dict) -> str:
    """The reason alone, without pydantic's 'Value error, ' prefix."""
    ctx = err.get("ctx") or {}
    if err.get("type") == "invalid_field":
        return ctx["reason"]
    msg = err.get("msg", "invalid")
    return msg.removeprefix("Value error, ")


def load_scene(data) -> Scene:
    """Validate a scene document (dict or JSON text); raise SceneError naming the field."""
    try:
        if isinstance(data, str | bytes):  # JSON: strict types (no "0.5" for 0.5, no true for 1)
            return Scene.model_validate_json(data, strict=True)
        return Scene.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        raise SceneError(error_path(err), error_message(err)) from exc


def _unit(v: tuple, what: str) -> tuple:
    a = np.asarray(v, dtype=float)
    n = np.linalg.norm(a)
    if not n > 0:
        raise ValueError(f"{what} must be a non-zero vector")
    return tuple(float(x) for x in a / n)


# --------------------------------------------------------------------------- materials


Band = Annotated[float, Field(ge=0.0, le=1.0, allow_inf_nan=False)]
RGB = tuple[Band, Band, Band]
"""Linear RGB with the ITU-R BT.709 (sRGB) primaries, each band in [0, 1] (engine/colour.py)."""
BandReflectance = Annotated[float, Field(ge=0.0, lt=1.0, allow_inf_nan=False)]
RGBReflectance = tuple[BandReflectance, BandReflectance, BandReflectance]


def _y(rgb) -> float:
    from .colour import luminance_y

    return luminance_y(rgb)


def _check_colour(rgb):
    """A source colour: a chromaticity, so only its direction matters; all three zero is refused."""
    if rgb is not None and not max(rgb) > 0:
        raise ValueError("a colour needs at least one band above 0 (it is normalised to the given flux)")
    return rgb


def _colour_field():
    return Field(
        default=None,
        description="Colour of the light as linear RGB (BT.709 / sRGB primaries), each band in "
        "[0, 1]; a chromaticity only: normalised so that the photometric quantity given stays "
        "the photometric quantity (docs/methods.md, 'Colour'). Default white.",
    )


class Material(_Model):
    """A Lambertian material; optionally transmitting (glazing); optionally coloured.

    ``reflectance`` and ``transmittance`` are photometric (CIE Y). With
    ``reflectance_rgb`` / ``transmittance_rgb`` (per band, linear BT.709 RGB) the grey value
    may be left out: it is then Y of the bands (0.2126 r + 0.7152 g + 0.0722 b); if both
    are given they must agree."""

    reflectance: float | None = Field(
        default=None,
        ge=0.0,
        lt=1.0,
        allow_inf_nan=False,
        description="Diffuse reflectance [0, 1) [-] (photometric); required unless reflectance_rgb is given.",
    )
    transmittance: float = Field(
        default=0.0,
        ge=0.0,
        lt=1.0,
        allow_inf_nan=False,
        description="Transmittance at normal incidence [0, 1) [-] (glazing).",
    )
    transmission_model: Literal["constant", "fresnel_glass"] = Field(
        default="constant",
        description="'constant': τ at every angle; 'fresnel_glass': angular dependence of "
        "clear glass, τ at normal incidence as given.",
    )
    reflectance_rgb: RGBReflectance | None = Field(
        default=None, description="Diffuse reflectance per band (r, g, b), each in [0, 1) [-]."
    )
    transmittance_rgb: RGBReflectance | None = Field(
        default=None, description="Normal-incidence transmittance per band (r, g, b), each in [0, 1) [-]."
    )

    @model_validator(mode="after")
    def _energy(self) -> Material:
        if self.reflectance is None:
            if self.reflectance_rgb is None:
                raise field_error(("reflectance",), "give reflectance or reflectance_rgb")
            object.__setattr__(self, "reflectance", _y(self.reflectance_rgb))  # frozen model
        if self.transmittance_rgb is not None and "transmittance" not in self.model_fields_set:
            object.__setattr__(self, "transmittance", _y(self.transmittance_rgb))
        for grey, rgb in (("reflectance", "reflectance_rgb"), ("transmittance", "transmittance_rgb")):
            bands = getattr(self, rgb)
            if bands is not None and abs(_y(bands) - getattr(self, grey)) > 1e-6:
                raise field_error(
                    (grey,),
                    f"{getattr(self, grey):g} is not the photometric value of {rgb} "
                    f"(0.2126 r + 0.7152 g + 0.0722 b = {_y(bands):.6g}); give one or make them agree",
                )
        if self.reflectance + self.transmittance > 1.0:
            raise ValueError(f"reflectance + transmittance = {self.reflectance + self.transmittance:g} > 1")
        rho = self.reflectance_rgb or (self.reflectance,) * 3
        tau = self.transmittance_rgb or (self.transmittance,) * 3
        for c, (r, t) in enumerate(zip(rho, tau, strict=True)):
            if r + t > 1.0:
                where = "reflectance_rgb" if self.reflectance_rgb is not None else "transmittance_rgb"
                raise field_error(
                    (where, c), f"reflectance + transmittance = {r + t:g} > 1 in band {'rgb'[c]}"
                )
        return self


# ---------------------------------------------------------------------------- surfaces


class Aperture(_Model):
    """A polygon in its parent's plane, cut out of the parent and filled with a material."""

    name: Name
    material: Name
    vertices: Polygon3

    _v = field_validator("vertices")(_check_polygon)


class Hole(_Model):
    """A polygon in its parent's plane, cut out and left open."""

    name: Name | None = None
    vertices: Polygon3

    _v = field_validator("vertices")(_check_polygon)


class Surface(_Model):
    """A planar polygon with a material; its front side faces into the room."""

    name: Name
    material: Name
    vertices: Polygon3
    apertures: list[Aperture] = Field(default_factory=list)
    holes: list[Hole] = Field(default_factory=list)
    two_sided: bool = Field(default=False, description="Both faces reflect (shades, furniture).")
    room: Name | None = Field(
        default=None, description="The room this surface belongs to; none for context (shades, site)."
    )

    _v = field_validator("vertices")(_check_polygon)

    @model_validator(mode="after")
    def _cutouts_in_parent(self) -> Surface:
        frame = plane_frame(np.asarray(self.vertices, dtype=float))
        parent = shapely.Polygon(frame.to_2d(np.asarray(self.vertices, dtype=float)))
        if not parent.is_valid:
            raise field_error(("vertices",), "polygon crosses itself")
        cut = []
        for kind, items in (("apertures", self.apertures), ("holes", self.holes)):
            for k, item in enumerate(items):
                v = np.asarray(item.vertices, dtype=float)
                off = np.abs(frame.distance_m(v)).max()
                if off > TOL.in_plane_m:
                    raise field_error(
                        (kind, k, "vertices"),
                        f"not in the plane of its parent surface (a vertex is {off:.4g} m off the plane)",
                    )
                poly = shapely.Polygon(frame.to_2d(v))
                if not poly.is_valid:
                    raise field_error((kind, k, "vertices"), "polygon crosses itself")
                if not parent.buffer(TOL.boundary_m).covers(poly):
                    raise field_error((kind, k, "vertices"), "lies outside its parent surface's boundary")
                for j, other in cut:
                    if other.intersection(poly).area > TOL.min_area_m2:
                        raise field_error((kind, k, "vertices"), f"overlaps {j}")
                cut.append((f"{kind}[{k}]", poly))
        return self


# -------------------------------------------------------------------------- luminaires


class PointLuminaire(_Model):
    """An isotropic point source: I = Φ / 4π."""

    type: Literal["point"]
    name: Name
    group: Name | None = Field(
        default=None, description="Luminaire group for separate results (default: the name)."
    )
    colour: RGB | None = _colour_field()

    _colour = field_validator("colour")(_check_colour)
    position: Vec3 = Field(description="Position [m].")
    intensity_cd: float | None = Field(
        default=None, ge=0, le=MAX_INTENSITY_CD, allow_inf_nan=False, description="[cd]"
    )
    flux_lm: float | None = Field(default=None, ge=0, le=MAX_FLUX_LM, allow_inf_nan=False, description="[lm]")

    @model_validator(mode="after")
    def _one_of(self) -> PointLuminaire:
        if (self.intensity_cd is None) == (self.flux_lm is None):
            raise ValueError("give exactly one of intensity_cd and flux_lm")
        return self

    @property
    def total_intensity_cd(self) -> float:
        """Intensity in every direction [cd]."""
        return self.intensity_cd if self.intensity_cd is not None else self.flux_lm / (4 * np.pi)

    @property
    def total_flux_lm(self) -> float:
        """Flux [lm]."""
        return 4 * np.pi * self.total_intensity_cd


class LambertianPointLuminaire(_Model):
    """A point source with I(γ) = I₀ cos γ about its aim (a small downlight): Φ = π I₀."""

    type: Literal["lambertian_point"]
    name: Name
    group: Name | None = Field(
        default=None, description="Luminaire group for separate results (default: the name)."
    )
    colour: RGB | None = _colour_field()

    _colour = field_validator("colour")(_check_colour)
    position: Vec3 = Field(description="Position [m].")
    aim: Vec3 = Field(default=(0.0, 0.0, -1.0), description="Direction of peak intensity.")
    intensity_cd: float | None = Field(
        default=None, ge=0, le=MAX_INTENSITY_CD, allow_inf_nan=False, description="I₀ [cd]"
    )
    flux_lm: float | None = Field(default=None, ge=0, le=MAX_FLUX_LM, allow_inf_nan=False, description="[lm]")

    _aim = field_validator("aim")(lambda v: _unit(v, "aim"))

    @model_validator(mode="after")
    def _one_of(self) -> LambertianPointLuminaire:
        if (self.intensity_cd is None) == (self.flux_lm is None):
            raise ValueError("give exactly one of intensity_cd and flux_lm")
        return self

    @property
    def peak_intensity_cd(self) -> float:
        """I₀ [cd]."""
        return self.intensity_cd if self.intensity_cd is not None else self.flux_lm / np.pi

    @property
    def total_flux_lm(self) -> float:
        """Flux [lm]."""
        return np.pi * self.peak_intensity_cd


class LambertianPanel(_Model):
    """A one-sided rectangular Lambertian emitter: L = Φ / (π A) on its front face.

    Side a of ``size_m`` runs along +x, unless the normal is parallel to x, then along +y.
    """

    type: Literal["lambertian_panel"]
    name: Name
    group: Name | None = Field(
        default=None, description="Luminaire group for separate results (default: the name)."
    )
    colour: RGB | None = _colour_field()

    _colour = field_validator("colour")(_check_colour)
    center: Vec3 = Field(description="Centre [m].")
    size_m: tuple[
        Annotated[float, Field(ge=MIN_LENGTH_M, le=MAX_LENGTH_M, allow_inf_nan=False)],
        Annotated[float, Field(ge=MIN_LENGTH_M, le=MAX_LENGTH_M, allow_inf_nan=False)],
    ] = Field(description="Side lengths (a, b) [m].")
    normal: Vec3 = Field(default=(0.0, 0.0, -1.0), description="Emitting side's normal.")
    flux_lm: float = Field(ge=0, le=MAX_FLUX_LM, allow_inf_nan=False, description="[lm]")

    _n = field_validator("normal")(lambda v: _unit(v, "normal"))

    @property
    def total_flux_lm(self) -> float:
        """Flux [lm]."""
        return self.flux_lm

    def corners_m(self) -> np.ndarray:
        """(4, 3) corners [m], wound so the right-hand rule gives ``normal``."""
        n = np.asarray(self.normal)
        ref = np.array([0.0, 1.0, 0.0]) if abs(n[0]) > 1 - 1e-9 else np.array([1.0, 0.0, 0.0])
        a_dir = ref - (ref @ n) * n
        a_dir /= np.linalg.norm(a_dir)
        b_dir = np.cross(n, a_dir)
        a, b = self.size_m
        c = np.asarray(self.center)
        ha, hb = 0.5 * a * a_dir, 0.5 * b * b_dir
        return np.array([c - ha - hb, c + ha - hb, c + ha + hb, c - ha + hb])


class PhotometricFile(_Model):
    """The text of one photometric file: exactly one of ``ies`` (LM-63) and ``ldt`` (EULUMDAT)."""

    ies: str | None = Field(default=None, max_length=5_000_000)
    ldt: str | None = Field(default=None, max_length=5_000_000)

    @model_validator(mode="after")
    def _one_of(self) -> PhotometricFile:
        if (self.ies is None) == (self.ldt is None):
            raise ValueError("give exactly one of ies and ldt")
        return self


class PhotometricLuminaire(_Model):
    """A luminaire described by a photometric file (IES LM-63 or EULUMDAT).

    With aim −z and spin 0 the C0 plane points along +x and C90 along +y; ``spin_deg``
    turns it counter-clockwise seen from behind the luminaire looking along the aim.
    """

    type: Literal["photometric"]
    name: Name
    group: Name | None = Field(
        default=None, description="Luminaire group for separate results (default: the name)."
    )
    colour: RGB | None = _colour_field()

    _colour = field_validator("colour")(_check_colour)
    position: Vec3 = Field(description="Photometric centre [m].")
    aim: Vec3 = Field(default=(0.0, 0.0, -1.0), description="Direction of nadir (γ = 0).")
    spin_deg: FiniteFloat = Field(default=0.0, description="Rotation about the aim [deg].")
    ies: str | None = Field(default=None, max_length=5_000_000, description="IES LM-63 text.")
    ldt: str | None = Field(default=None, max_length=5_000_000, description="EULUMDAT text.")
    file: Name | None = Field(default=None, description="Key into the scene's photometric_files.")
    maintenance_factor: float = Field(default=1.0, gt=0, le=1, allow_inf_nan=False)
    flux_lm: float | None = Field(
        default=None, ge=0, le=MAX_FLUX_LM, allow_inf_nan=False, description="Rescale to this flux [lm]."
    )

    _aim = field_validator("aim")(lambda v: _unit(v, "aim"))

    @model_validator(mode="after")
    def _one_source(self) -> PhotometricLuminaire:
        given = [x is not None for x in (self.ies, self.ldt, self.file)]
        if sum(given) != 1:
            raise ValueError("give exactly one of ies, ldt and file")
        return self


Luminaire = Annotated[
    PointLuminaire | LambertianPointLuminaire | LambertianPanel | PhotometricLuminaire,
    Field(discriminator="type"),
]


# --------------------------------------------------------------------------------- sky


class Location(_Model):
    latitude_deg: float = Field(ge=-90, le=90, allow_inf_nan=False, description="[deg], north positive")
    longitude_deg: float = Field(ge=-180, le=180, allow_inf_nan=False, description="[deg], east positive")
    elevation_m: float = Field(default=0.0, ge=-500, le=9000, allow_inf_nan=False, description="[m]")


class _SkyBase(_Model):
    horizontal_illuminance_lx: float = Field(
        ge=MIN_SKY_ILLUMINANCE_LX,
        le=MAX_ILLUMINANCE_LX,
        allow_inf_nan=False,
        description="Unobstructed horizontal illuminance from the sky vault alone [lx].",
    )
    ground_reflectance: float = Field(default=0.2, ge=0, le=1, allow_inf_nan=False)
    colour: RGB | None = _colour_field()

    _colour = field_validator("colour")(_check_colour)
    sun_altitude_deg: float | None = Field(default=None, ge=-90, le=90, allow_inf_nan=False)
    sun_azimuth_deg: float | None = Field(
        default=None, ge=0, lt=360, allow_inf_nan=False, description="Clockwise from north [deg]."
    )
    location: Location | None = None
    datetime: dt.datetime | None = Field(default=None, description="ISO 8601 with UTC offset.")
    direct_normal_illuminance_lx: float | None = Field(
        default=None,
        ge=0,
        le=MAX_ILLUMINANCE_LX,
        allow_inf_nan=False,
        description="Direct sun, normal incidence [lx].",
    )

    @model_validator(mode="after")
    def _sun(self):
        given_angles = (self.sun_altitude_deg is None, self.sun_azimuth_deg is None)
        if given_angles[0] != given_angles[1]:
            raise ValueError("give both sun_altitude_deg and sun_azimuth_deg, or neither")
        if (self.location is None) != (self.datetime is None):
            raise ValueError("give both location and datetime, or neither")
        if self.sun_altitude_deg is not None and self.location is not None:
            raise ValueError("give the sun position either as angles or as location + datetime")
        if self.datetime is not None and self.datetime.utcoffset() is None:
            raise field_error(("datetime",), "needs a UTC offset, e.g. 2024-06-21T12:00:00+02:00")
        if self.direct_normal_illuminance_lx is not None and not self.has_sun_position:
            raise ValueError("direct_normal_illuminance_lx needs a sun position")
        return self

    @property
    def has_sun_position(self) -> bool:
        return self.sun_altitude_deg is not None or self.location is not None


class UniformSky(_SkyBase):
    type: Literal["uniform"]


class CIEOvercastSky(_SkyBase):
    """Moon & Spencer: L(θ) = L_z (1 + 2 cos θ) / 3."""

    type: Literal["cie_overcast"]


class CIEGeneralSky(_SkyBase):
    """One of the 15 CIE standard general skies (ISO 15469 / CIE S 011)."""

    type: Literal["cie_general"]
    sky_type: int = Field(ge=1, le=15)

    @model_validator(mode="after")
    def _needs_sun(self) -> CIEGeneralSky:
        if not self.has_sun_position:
            raise ValueError("a CIE general sky needs a sun position")
        return self


class PerezSky(_Model):
    """Perez all-weather sky from weather-file quantities; normalised by its own diffuse."""

    type: Literal["perez"]
    direct_normal_irradiance_w_m2: float | None = Field(
        default=None, ge=0, le=MAX_IRRADIANCE_W_M2, allow_inf_nan=False
    )
    diffuse_horizontal_irradiance_w_m2: float | None = Field(
        default=None, ge=0, le=MAX_IRRADIANCE_W_M2, allow_inf_nan=False
    )
    direct_normal_illuminance_lx: float | None = Field(
        default=None, ge=0, le=MAX_ILLUMINANCE_LX, allow_inf_nan=False
    )
    diffuse_horizontal_illuminance_lx: float | None = Field(
        default=None, ge=0, le=MAX_ILLUMINANCE_LX, allow_inf_nan=False
    )
    ground_reflectance: float = Field(default=0.2, ge=0, le=1, allow_inf_nan=False)
    colour: RGB | None = _colour_field()

    _colour = field_validator("colour")(_check_colour)
    sun_altitude_deg: float | None = Field(default=None, ge=-90, le=90, allow_inf_nan=False)
    sun_azimuth_deg: float | None = Field(default=None, ge=0, lt=360, allow_inf_nan=False)
    location: Location | None = None
    datetime: dt.datetime | None = None
    day_of_year: int | None = Field(default=None, ge=1, le=366)

    @model_validator(mode="after")
    def _inputs(self) -> PerezSky:
        irr = (self.direct_normal_irradiance_w_m2, self.diffuse_horizontal_irradiance_w_m2)
        ill = (self.direct_normal_illuminance_lx, self.diffuse_horizontal_illuminance_lx)
        if not (all(x is not None for x in irr) or all(x is not None for x in ill)):
            raise ValueError(
                "give direct_normal_ and diffuse_horizontal_ as irradiance [W/m²] or illuminance [lx]"
            )
        if (self.sun_altitude_deg is None) == (self.location is None):
            raise ValueError("give the sun position as angles or as location + datetime")
        if (self.location is None) != (self.datetime is None):
            raise ValueError("give both location and datetime, or neither")
        if self.datetime is not None and self.datetime.utcoffset() is None:
            raise field_error(("datetime",), "needs a UTC offset, e.g. 2024-06-21T12:00:00+02:00")
        return self


Sky = Annotated[UniformSky | CIEOvercastSky | CIEGeneralSky | PerezSky, Field(discriminator="type")]


# ----------------------------------------------------------------------------- sensors


class GridSensors(_Model):
    """A regular grid over a named surface, offset along its normal."""

    type: Literal["grid"]
    name: Name
    surface: Name
    height_m: float = Field(
        default=0.8, ge=0, le=MAX_LENGTH_M, allow_inf_nan=False, description="Offset along the normal [m]."
    )
    spacing_m: float = Field(
        default=0.5, ge=MIN_LENGTH_M, le=MAX_LENGTH_M, allow_inf_nan=False, description="[m]"
    )
    inset_m: float = Field(
        default=0.0, ge=0, le=MAX_LENGTH_M, allow_inf_nan=False, description="Margin from the edges [m]."
    )
    room: Name | None = Field(default=None, description="The room reported; default: the surface's room.")


class PointSensors(_Model):
    """Points with normals (default +z); measure light arriving on the normal's side."""

    type: Literal["points"]
    name: Name
    points: Annotated[list[Vec3], Field(min_length=1)]
    normals: list[Vec3] | None = None
    room: Name | None = Field(default=None, description="The room these points belong to.")
    areas_m2: list[Annotated[float, Field(ge=0, allow_inf_nan=False)]] | None = Field(
        default=None, description="Floor area each point stands for [m²] (area-weighted metrics)."
    )

    @model_validator(mode="after")
    def _normals(self) -> PointSensors:
        if self.normals is not None:
            if len(self.normals) != len(self.points):
                raise field_error(("normals",), f"{len(self.normals)} given for {len(self.points)} points")
            for k, n in enumerate(self.normals):
                if not np.linalg.norm(n) > 0:
                    raise field_error(("normals", k), "must be a non-zero vector")
        if self.areas_m2 is not None and len(self.areas_m2) != len(self.points):
            raise field_error(("areas_m2",), f"{len(self.areas_m2)} given for {len(self.points)} points")
        return self


class AutoGrid(_Model):
    """A workplane grid made per room over its floor where no grid is given (importers)."""

    height_m: float = Field(default=0.8, ge=0, allow_inf_nan=False, description="Above the floor [m].")
    spacing_m: float = Field(default=0.5, gt=0, allow_inf_nan=False, description="Point spacing [m].")
    inset_m: float = Field(default=0.5, ge=0, allow_inf_nan=False, description="Margin from the walls [m].")


SensorSet = Annotated[GridSensors | PointSensors, Field(discriminator="type")]


# ---------------------------------------------------------------------------- settings

QUALITY_PRESETS: dict[str, dict[str, float]] = {
    "draft": {"patch_size_m": 0.5, "rays_per_patch": 256, "sensor_rays": 512},
    "standard": {"patch_size_m": 0.25, "rays_per_patch": 1024, "sensor_rays": 2048},
    "high": {"patch_size_m": 0.15, "rays_per_patch": 4096, "sensor_rays": 8192},
}


HEMICUBE_RESOLUTION_DEFAULT = 64
HEMICUBE_RESOLUTION_MIN = 8
HEMICUBE_RESOLUTION_MAX = 512
"""Bounds of ``settings.hemicube_resolution`` [pixels across the top face]: 3·512² ≈ 786k
rays per patch at most."""


class Settings(_Model):
    """Computation settings; unset ray and patch settings come from the quality preset."""

    seed: int = Field(default=0, ge=0, lt=2**63)
    quality: Literal["draft", "standard", "high"] = "standard"
    patch_size_m: float | None = Field(
        default=None,
        ge=MIN_LENGTH_M,
        le=MAX_LENGTH_M,
        allow_inf_nan=False,
        description="Largest patch side [m].",
    )
    rays_per_patch: int | None = Field(default=None, ge=1, le=1_000_000)
    sensor_rays: int | None = Field(default=None, ge=1, le=10_000_000)
    form_factors: Literal["hemisphere", "exact", "hemicube", "hemicube_raster"] = Field(
        default="hemisphere",
        description="'hemisphere': cosine-weighted rays; 'exact': contour integral with "
        "shadow-ray visibility (O(n²), small scenes); 'hemicube': one ray per hemicube "
        "pixel from each patch centre; 'hemicube_raster': the same hemicube drawn by VTK's "
        "OpenGL pipeline (no glazing or holes). docs/methods.md.",
    )
    hemicube_resolution: int = Field(
        default=HEMICUBE_RESOLUTION_DEFAULT,
        ge=HEMICUBE_RESOLUTION_MIN,
        le=HEMICUBE_RESOLUTION_MAX,
        description="Pixels across the hemicube's top face (even; 3·N² pixels per patch); "
        "only for the hemicube methods.",
    )
    solver: Literal["jacobi", "gauss_seidel", "southwell", "direct", "gmres"] = Field(
        default="gmres",
        description="'gmres' (Krylov, about half Jacobi's products with K), 'jacobi', "
        "'gauss_seidel', 'southwell' (progressive, reports intermediate pictures) or 'direct' "
        "(sparse LU, small scenes); every one stops at the same relative residual.",
    )
    tolerance: float = Field(default=1e-6, gt=0, lt=1, description="Relative residual to stop at.")
    max_iterations: int = Field(default=10_000, ge=1, le=1_000_000)
    mesh: Literal["uniform", "adaptive"] = Field(
        default="uniform",
        description="'uniform': patches of settings.patch_size_m; 'adaptive': coarse-to-fine "
        "(hierarchical radiosity): patches of patch_size_m subdivided where direct light varies "
        "and where links carry much light, results on the leaf elements (luminaires, sky and sun "
        "through one-sided glazing and holes, colour; no glazing in two-sided surfaces or surfaces "
        "beyond a pane, tinted glazing, observers or annual runs). docs/methods.md.",
    )
    mesh_levels: int = Field(
        default=3,
        ge=0,
        le=6,
        description="Adaptive mesh: deepest subdivision of a patch (leaves down to "
        "patch_size_m / 2**mesh_levels).",
    )
    mesh_tolerance: float = Field(
        default=0.5,
        gt=0,
        le=10,
        allow_inf_nan=False,
        description="Adaptive mesh: a leaf is subdivided while its direct illuminance varies "
        "by more than this fraction of the scene's mean direct illuminance; links and sensor "
        "links refine at 1/25 and 1/100 of that (docs/methods.md).",
    )

    @field_validator("hemicube_resolution")
    @classmethod
    def _even_resolution(cls, v: int) -> int:
        if v % 2:
            raise ValueError(f"must be even (the side faces are N × N/2 pixels), got {v}")
        return v

    def resolved(self) -> ResolvedSettings:
        preset = QUALITY_PRESETS[self.quality]
        return ResolvedSettings(
            seed=self.seed,
            patch_size_m=self.patch_size_m or preset["patch_size_m"],
            rays_per_patch=self.rays_per_patch or int(preset["rays_per_patch"]),
            sensor_rays=self.sensor_rays or int(preset["sensor_rays"]),
            form_factors=self.form_factors,
            hemicube_resolution=self.hemicube_resolution,
            solver=self.solver,
            tolerance=self.tolerance,
            max_iterations=self.max_iterations,
            mesh=self.mesh,
            mesh_levels=self.mesh_levels,
            mesh_tolerance=self.mesh_tolerance,
        )


class ResolvedSettings(_Model):
    """Settings with every preset value filled in."""

    seed: int
    patch_size_m: float
    rays_per_patch: int
    sensor_rays: int
    form_factors: str
    hemicube_resolution: int
    solver: str
    tolerance: float
    max_iterations: int
    mesh: str = "uniform"
    mesh_levels: int = 3
    mesh_tolerance: float = 0.5

    @property
    def form_factor_rays_per_patch(self) -> int:
        """Rays cast from each patch by the form-factor method: ``rays_per_patch``, or the
        hemicube's 3·N² pixels (one ray, or one drawn pixel, each)."""
        if self.form_factors in ("hemicube", "hemicube_raster"):
            return 3 * self.hemicube_resolution**2
        return self.rays_per_patch


# ----------------------------------------------------------------------------- renders


class View(_Model):
    """A camera for a picture of the room."""

    name: Name
    position: Vec3 = Field(description="Camera position [m].")
    target: Vec3 = Field(description="Point looked at [m].")
    up: Vec3 = (0.0, 0.0, 1.0)
    fov_deg: float = Field(default=60.0, gt=1, lt=179, description="Vertical field of view [deg].")
    width_px: int = Field(default=1200, ge=16, le=8192)
    height_px: int = Field(default=800, ge=16, le=8192)


MAX_FISHEYE_PX = 2048
"""Largest fisheye map side of an observer [px] (4.2 Mpx: one ray per pixel)."""
PARALLEL_COS = 1.0 - 1e-9
"""|cos| between an observer's view and up above which up is refused as parallel [-]."""


class Observer(_Model):
    """An eye for glare (docs/glare.md): position [m], view direction and up vector (need
    not be unit), and the side of its angular-fisheye luminance map [px].

    The up vector is made orthogonal to the view direction (Gram–Schmidt); it must not
    be parallel to it. ``engine.glare.observer.view_frame`` gives the unit frame.
    """

    name: Name
    position: Vec3 = Field(description="Eye position [m].")
    direction: Vec3 = Field(description="View direction (the fisheye's centre).")
    up: Vec3 = Field(default=(0.0, 0.0, 1.0), description="Up vector of the view.")
    resolution_px: int = Field(
        default=512, ge=16, le=MAX_FISHEYE_PX, description="Side of the fisheye luminance map [px]."
    )

    @model_validator(mode="after")
    def _frame(self) -> Observer:
        d = np.asarray(self.direction, dtype=float)
        u = np.asarray(self.up, dtype=float)
        if not np.linalg.norm(d) > 0:
            raise field_error(("direction",), "must be a non-zero vector")
        if not np.linalg.norm(u) > 0:
            raise field_error(("up",), "must be a non-zero vector")
        if abs(d @ u) / (np.linalg.norm(d) * np.linalg.norm(u)) > PARALLEL_COS:
            raise field_error(("up",), "must not be parallel to direction")
        return self

    def frame(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(view, up, right) unit vectors (3,) each: up ⟂ view, right = view × up."""
        from .glare.observer import view_frame

        return view_frame(self.direction, self.up)


class RenderSettings(_Model):
    """How pictures are drawn."""

    enabled: bool = True
    styles: list[Literal["natural", "false_color"]] = ["natural", "false_color"]
    colormap: str = Field(default="inferno", max_length=50)
    scale: Literal["linear", "log"] = "linear"
    luminance_range_cd_m2: tuple[FiniteFloat, FiniteFloat] | None = None
    illuminance_range_lx: tuple[FiniteFloat, FiniteFloat] | None = None
    auto_views: bool = Field(default=True, description="Add interior, axonometric and plan views.")


# ------------------------------------------------------------------- EN 17037 block

EN17037_FIRST_DATE = (2, 1)
EN17037_LAST_DATE = (3, 21)
"""EN 17037 exposure to sunlight: the chosen date lies from 1 February to 21 March."""
EN17037_MAX_REFERENCES = 64
"""Most sunlight points or view-out positions in a scene (each traces ~10⁴–7·10⁴ rays)."""


class SunlightReference(_Model):
    """A reference point for EN 17037 exposure to sunlight (docs/glare.md): on the inner
    face of the window (place it a few mm inside the glass), at the centre of its width,
    at least 1.2 m above the floor and 0.3 m above the sill."""

    name: Name
    point: Vec3 = Field(description="Reference point [m].")
    date: dt.date = Field(description="The chosen date, 1 February to 21 March.")
    min_altitude_deg: float = Field(
        ge=0, lt=90, allow_inf_nan=False, description="γ_min: the sun counts above it [deg] (no default)."
    )
    step_min: float = Field(default=1.0, ge=0.1, le=60, allow_inf_nan=False, description="Time step [min].")

    @field_validator("date")
    @classmethod
    def _in_window(cls, v: dt.date) -> dt.date:
        if not EN17037_FIRST_DATE <= (v.month, v.day) <= EN17037_LAST_DATE:
            raise ValueError(f"EN 17037 asks for a date between 1 February and 21 March, got {v}")
        return v


class ViewOutReference(_Model):
    """A position for EN 17037 view out and the view openings it looks through (names of
    transmitting surfaces or apertures; holes are not view openings here)."""

    name: Name
    position: Vec3 = Field(description="Eye position [m].")
    openings: Annotated[list[Name], Field(min_length=1)]


class En17037(_Model):
    """The scene's EN 17037 checks (docs/glare.md): the result gets an ``en17037`` section
    with the level reached per criterion."""

    location: Location | None = Field(default=None, description="The site; default: the sky's location.")
    utc_offset_h: float | None = Field(
        default=None,
        ge=-14,
        le=14,
        allow_inf_nan=False,
        description="Clock of the date [h]; default round(lon/15).",
    )
    sunlight: list[SunlightReference] = Field(default_factory=list, max_length=EN17037_MAX_REFERENCES)
    view_out: list[ViewOutReference] = Field(default_factory=list, max_length=EN17037_MAX_REFERENCES)
    daylight_sensors: list[Name] = Field(
        default_factory=list, description="Sensor sets forming the reference plane (daylight provision)."
    )
    median_external_diffuse_lx: float | None = Field(
        default=None,
        gt=0,
        le=MAX_ILLUMINANCE_LX,
        allow_inf_nan=False,
        description="E_v,d,med of the site for the daylight-factor method [lx].",
    )
    opening: Literal["vertical", "horizontal"] = Field(
        default="vertical", description="Daylight openings in vertical or horizontal surfaces."
    )


def check_en17037(scene: Scene) -> None:
    """Cross-references of the ``en17037`` block (names, a site for sunlight)."""
    block = scene.en17037
    if block is None:
        return
    elements = {s.name: s.material for s in scene.surfaces}
    elements |= {a.name: a.material for s in scene.surfaces for a in s.apertures}
    for k, ref in enumerate(block.view_out):
        for j, name in enumerate(ref.openings):
            where = ("en17037", "view_out", k, "openings", j)
            if name not in elements:
                raise field_error(where, f"unknown surface or aperture {name!r}")
            if not scene.materials[elements[name]].transmittance > 0:
                raise field_error(where, f"{name!r} does not transmit light: no view out through it")
    sets = {s.name for s in scene.sensors}
    for k, name in enumerate(block.daylight_sensors):
        if name not in sets:
            raise field_error(("en17037", "daylight_sensors", k), f"unknown sensor set {name!r}")
    if (
        block.sunlight
        and block.location is None
        and getattr(scene.sky, "location", None) is None
        and scene.annual is None  # an annual run has its weather's site
    ):
        raise field_error(
            ("en17037", "location"), "exposure to sunlight needs the site (or a sky with a location)"
        )
    for key, refs in (("sunlight", block.sunlight), ("view_out", block.view_out)):
        seen: dict[str, int] = {}
        for k, ref in enumerate(refs):
            if ref.name in seen:
                raise field_error(("en17037", key, k, "name"), f"duplicate name {ref.name!r}")
            seen[ref.name] = k


# ------------------------------------------------------------------------------- scene


class Scene(_Model):
    """A room: geometry, materials, luminaires, sky and sensors (scene document v1)."""

    version: Literal[1] = 1
    name: Name = "scene"
    north_deg: FiniteFloat = Field(default=0.0, description="North, counter-clockwise from +y [deg].")
    materials: dict[Name, Material]
    surfaces: Annotated[list[Surface], Field(min_length=1)]
    photometric_files: dict[Name, PhotometricFile] = Field(default_factory=dict)
    luminaires: list[Luminaire] = Field(default_factory=list)
    sky: Sky | None = None
    sensors: list[SensorSet] = Field(default_factory=list)
    settings: Settings = Field(default_factory=Settings)
    views: list[View] = Field(default_factory=list)
    observers: list[Observer] = Field(
        default_factory=list, description="Eyes at which glare is evaluated (docs/glare.md)."
    )
    render: RenderSettings = Field(default_factory=RenderSettings)
    origin_m: tuple[FiniteFloat, FiniteFloat, FiniteFloat] = Field(
        default=(0.0, 0.0, 0.0),
        description="Where this document's (0, 0, 0) lies in the source model's frame [m]: an "
        "importer recentres a model far from its origin (georeferenced) for ray tracing; "
        "original coordinates = scene coordinates + origin_m.",
    )
    en17037: En17037 | None = Field(default=None, description="EN 17037 checks (docs/glare.md).")
    annual: Annual | None = Field(
        default=None, description="Annual climate-based daylight options (docs/annual.md)."
    )

    @model_validator(mode="after")
    def _references(self) -> Scene:
        def unique(items, what):
            seen: dict[str, int] = {}
            for k, name in items:
                if name in seen:
                    raise field_error((what, k, "name"), f"duplicate name {name!r}")
                seen[name] = k

        element_names = []
        for k, s in enumerate(self.surfaces):
            if s.material not in self.materials:
                raise field_error(("surfaces", k, "material"), f"unknown material {s.material!r}")
            element_names.append((k, s.name))
            for j, a in enumerate(s.apertures):
                if a.material not in self.materials:
                    raise field_error(
                        ("surfaces", k, "apertures", j, "material"), f"unknown material {a.material!r}"
                    )
                element_names.append((k, a.name))
        unique(element_names, "surfaces")
        unique([(k, x.name) for k, x in enumerate(self.luminaires)], "luminaires")
        unique([(k, x.name) for k, x in enumerate(self.sensors)], "sensors")
        unique([(k, x.name) for k, x in enumerate(self.views)], "views")
        unique([(k, x.name) for k, x in enumerate(self.observers)], "observers")
        surface_names = {s.name for s in self.surfaces}
        for k, sensor in enumerate(self.sensors):
            if sensor.type == "grid" and sensor.surface not in surface_names:
                raise field_error(("sensors", k, "surface"), f"unknown surface {sensor.surface!r}")
        for k, lum in enumerate(self.luminaires):
            if lum.type == "photometric" and lum.file is not None:
                if lum.file not in self.photometric_files:
                    raise field_error(("luminaires", k, "file"), f"unknown photometric file {lum.file!r}")
        check_annual_references(self)
        check_en17037(self)
        return self

    @model_validator(mode="after")
    def _group_colours(self) -> Scene:
        """The luminaires of one group share one colour (a group's light is one source
        group of the solve, scaled per band as a whole: engine/colour.py)."""
        first: dict[str, tuple] = {}
        for k, lum in enumerate(self.luminaires):
            group = lum.group or lum.name
            colour = tuple(lum.colour) if lum.colour is not None else (1.0, 1.0, 1.0)
            seen = first.setdefault(group, (colour, k))
            if not np.allclose(np.asarray(seen[0]) / max(seen[0]), np.asarray(colour) / max(colour)):
                raise field_error(
                    ("luminaires", k, "colour"),
                    f"luminaires of group {group!r} must share one colour (luminaires[{seen[1]}] has {list(seen[0])})",
                )
        return self

    @model_validator(mode="after")
    def _adaptive_mesh(self) -> Scene:
        """``settings.mesh = "adaptive"`` refuses what it does not model
        (engine.hierarchical.simulate.adaptive_refusal says what)."""
        if self.settings.mesh == "adaptive":
            from .hierarchical.simulate import adaptive_refusal

            reason = adaptive_refusal(self)
            if reason is not None:
                raise field_error(("settings", "mesh"), reason)
        return self


# ------------------------------------------------------------------------------ annual
# The scene document's ``annual`` block (docs/annual.md, "The annual block"): the weather,
# the occupancy schedule, the sky subdivision, window groups with operable shades and
# the metric options of an annual climate-based run (engine.annual.run.simulate_annual).

ANNUAL_MAX_SHADE_GROUPS = 12
"""Shade groups of an annual run (LM-83 operation searches their subsets exhaustively;
engine.annual.shading.MAX_GROUPS)."""
ANNUAL_MAX_WEATHER_TEXT_CHARS = 20_000_000
"""Largest inline weather file [characters] (an EPW year is about 1.6 MB)."""
ANNUAL_MAX_RECORDS = 8784
"""Most records of inline weather arrays (a leap year of hours)."""

ClockHour = Annotated[float, Field(ge=0, le=24, allow_inf_nan=False)]
Fraction = Annotated[float, Field(ge=0, le=1, allow_inf_nan=False)]
Lux = Annotated[float, Field(gt=0, le=MAX_ILLUMINANCE_LX, allow_inf_nan=False)]
Irradiance = Annotated[float, Field(ge=0, le=MAX_IRRADIANCE_W_M2, allow_inf_nan=False)]
Illuminance = Annotated[float, Field(ge=0, le=MAX_ILLUMINANCE_LX, allow_inf_nan=False)]


class WeatherText(_Model):
    """A weather file's text given inline (EPW, or TMY3 CSV; told apart by the first line:
    an EPW starts with ``LOCATION``). ``name`` is the file name the result reports."""

    name: Name = "inline.epw"
    text: str = Field(min_length=1, max_length=ANNUAL_MAX_WEATHER_TEXT_CHARS)


class WeatherArrays(_Model):
    """Hourly weather as arrays (engine.annual.weather.weather_from_arrays): hour-ending
    ISO 8601 stamps with a UTC offset, and direct-normal / diffuse-horizontal values as
    irradiance [W/m²] or illuminance [lx] (at least one complete pair)."""

    name: Name = "inline"
    hour_end: Annotated[list[dt.datetime], Field(min_length=1, max_length=ANNUAL_MAX_RECORDS)]
    latitude_deg: float = Field(ge=-90, le=90, allow_inf_nan=False)
    longitude_deg: float = Field(ge=-180, le=180, allow_inf_nan=False)
    elevation_m: float = Field(default=0.0, ge=-500, le=9000, allow_inf_nan=False)
    utc_offset_h: float | None = Field(default=None, ge=-12, le=14, allow_inf_nan=False)
    direct_normal_irradiance_w_m2: list[Irradiance] | None = None
    diffuse_horizontal_irradiance_w_m2: list[Irradiance] | None = None
    direct_normal_illuminance_lx: list[Illuminance] | None = None
    diffuse_horizontal_illuminance_lx: list[Illuminance] | None = None
    dew_point_c: list[Annotated[float, Field(ge=-100, le=100, allow_inf_nan=False)]] | None = None

    @model_validator(mode="after")
    def _lengths(self) -> WeatherArrays:
        n = len(self.hour_end)
        for key in (
            "direct_normal_irradiance_w_m2",
            "diffuse_horizontal_irradiance_w_m2",
            "direct_normal_illuminance_lx",
            "diffuse_horizontal_illuminance_lx",
            "dew_point_c",
        ):
            values = getattr(self, key)
            if values is not None and len(values) != n:
                raise field_error((key,), f"{len(values)} values for {n} time stamps")
        for k, stamp in enumerate(self.hour_end):
            if stamp.utcoffset() is None:
                raise field_error(("hour_end", k), "needs a UTC offset, e.g. 2024-06-21T13:00:00-06:00")
        pairs = (
            ("direct_normal_irradiance_w_m2", "diffuse_horizontal_irradiance_w_m2"),
            ("direct_normal_illuminance_lx", "diffuse_horizontal_illuminance_lx"),
        )
        for a, b in pairs:
            if (getattr(self, a) is None) != (getattr(self, b) is None):
                missing = b if getattr(self, b) is None else a
                raise field_error((missing,), f"needed with {a if missing == b else b}")
        if all(getattr(self, a) is None for a, _ in pairs):
            raise ValueError(
                "give direct_normal_ and diffuse_horizontal_ as irradiance [W/m²] or illuminance [lx]"
            )
        return self


class WeatherInline(_Model):
    """Weather carried in the document: a file's text or hourly arrays (exactly one)."""

    file: WeatherText | None = None
    arrays: WeatherArrays | None = None

    @model_validator(mode="after")
    def _one_of(self) -> WeatherInline:
        if (self.file is None) == (self.arrays is None):
            raise ValueError("give exactly one of file and arrays")
        return self


class AnnualOccupancy(_Model):
    """Which weather records count (engine.annual.schedule; IES LM-83-12 2.2.1 by default:
    08:00–18:00 on the local clock every day). A record is occupied when the clock time of
    its middle lies in [start_hour, end_hour), or in one of ``hours`` (hour 8 =
    08:00–09:00); ``mask`` gives every record directly (one boolean per weather record,
    no clock). ``clock``: 'local' is the site's wall clock with the daylight-saving rules
    of ``annual.time_zone`` from the IANA tz database (as Python's zoneinfo reads it);
    'standard' is local standard time all year (the weather file's own clock)."""

    start_hour: ClockHour = 8.0
    end_hour: ClockHour = 18.0
    clock: Literal["local", "standard"] = "local"
    hours: Annotated[list[Annotated[int, Field(ge=0, le=23)]], Field(min_length=1, max_length=24)] | None = (
        None
    )
    mask: Annotated[list[bool], Field(min_length=1, max_length=ANNUAL_MAX_RECORDS)] | None = None

    @model_validator(mode="after")
    def _one_form(self) -> AnnualOccupancy:
        period = {"start_hour", "end_hour"} & self.model_fields_set
        if self.hours is not None and period:
            raise field_error(("hours",), f"give hours or {' and '.join(sorted(period))}, not both")
        if self.mask is not None and (period or self.hours is not None or "clock" in self.model_fields_set):
            raise field_error(("mask",), "a mask gives every record: no start_hour, end_hour, hours or clock")
        if self.hours is None and self.mask is None:
            if not self.start_hour < 24:
                raise field_error(("start_hour",), f"{self.start_hour:g} is outside [0, 24)")
            if not self.end_hour > self.start_hour:
                raise field_error(("end_hour",), f"must be after start_hour ({self.start_hour:g})")
        return self

    @property
    def needs_time_zone(self) -> bool:
        return self.mask is None and self.clock == "local"


class ShadeGroup(_Model):
    """A window group with an operable shade (LM-83-12 2.2.6 operation, engine.annual.shading):
    the openings it covers (aperture names, or names of holes) and its closed state: a
    fraction of the open state (``closed_fraction``, LM-83's 0.05 by default) or a second
    glazing material (``closed_material``, a key of ``materials``) replacing the openings'
    own when closed."""

    name: Name
    openings: Annotated[list[Name], Field(min_length=1)]
    closed_fraction: float | None = Field(default=None, ge=0, lt=1, allow_inf_nan=False)
    closed_material: Name | None = None

    @model_validator(mode="after")
    def _closed_state(self) -> ShadeGroup:
        if self.closed_fraction is not None and self.closed_material is not None:
            raise ValueError("give closed_fraction or closed_material, not both")
        return self

    @property
    def closed_fraction_or_default(self) -> float:
        """The closed/open ratio [-] (0.05 unless given; unused with closed_material)."""
        return 0.05 if self.closed_fraction is None else self.closed_fraction


class AnnualMetrics(_Model):
    """Metric options (docs/annual.md, "Metrics"): DA/cDA thresholds, the sDA and ASE
    parameters (IES LM-83-12: 300 lx / 50 %, 1000 lx / 250 h), the EN 17037 daylight
    provision (opening orientation; the daylight hours are the 12 records of each day with
    the highest sun, 4380 a year) and LEED v4.1 EQ Daylight option 1 (the sensor sets that
    are regularly occupied spaces; default every grid set)."""

    da_thresholds_lx: Annotated[list[Lux], Field(min_length=1, max_length=16)] = [300.0]
    sda_threshold_lx: Lux = 300.0
    sda_time_fraction: float = Field(default=0.5, gt=0, le=1, allow_inf_nan=False)
    ase_threshold_lx: Lux = 1000.0
    ase_hours: int = Field(default=250, ge=0, le=ANNUAL_MAX_RECORDS)
    en17037: bool = True
    en17037_opening: Literal["vertical", "horizontal"] = "vertical"
    leed_spaces: list[Name] | None = None


class Annual(_Model):
    """The scene's annual block (engine.annual.run.simulate_annual; docs/annual.md).

    weather: a weather file's name: for the CLI a path relative to the scene file (the
    ``--weather`` option overrides it); for the service a file of its weather library
    (``HELIODON_WEATHER_DIR``). Or ``weather_inline``: the file's text or hourly arrays.
    time_zone: the site's IANA zone (``America/Chicago``); needed by the 'local' clock.
    sky_subdivision: Reinhart MF 1 (Tregenza, 145 patches) to 4 (2305 patches).
    ground_reflectance: ρ of the ground outside [-].
    """

    weather: Name | None = None
    weather_inline: WeatherInline | None = None
    time_zone: Annotated[str, Field(min_length=1, max_length=100)] | None = None
    occupancy: AnnualOccupancy = Field(default_factory=AnnualOccupancy)
    sky_subdivision: int = Field(default=1, ge=1, le=4)
    ground_reflectance: float = Field(default=0.2, ge=0, le=1, allow_inf_nan=False)
    shade_groups: Annotated[list[ShadeGroup], Field(max_length=ANNUAL_MAX_SHADE_GROUPS)] = Field(
        default_factory=list
    )
    metrics: AnnualMetrics = Field(default_factory=AnnualMetrics)

    @model_validator(mode="after")
    def _own(self) -> Annual:
        if self.weather is not None and self.weather_inline is not None:
            raise field_error(("weather_inline",), "give weather (a file name) or weather_inline, not both")
        if self.time_zone is not None:
            import zoneinfo

            try:
                zoneinfo.ZoneInfo(self.time_zone)
            except (zoneinfo.ZoneInfoNotFoundError, ValueError, OSError):  # "America" is a folder
                raise field_error(
                    ("time_zone",), f"{self.time_zone!r} is not an IANA time zone name"
                ) from None
        elif self.occupancy.needs_time_zone:
            raise field_error(
                ("time_zone",),
                "occupancy clock 'local' (LM-83's) needs the site's IANA time zone, e.g. "
                "'America/Chicago', for its daylight-saving rules; or set occupancy.clock to 'standard'",
            )
        return self


def check_annual_references(scene: Scene) -> None:
    """The annual block's references to the rest of the scene: shade-group openings are
    aperture or hole names, each in one group; closed materials exist; LEED spaces are
    sensor sets. Raises PydanticCustomError naming e.g. annual.shade_groups[0].openings[1]."""
    annual = scene.annual
    if annual is None:
        return
    openings = {a.name for s in scene.surfaces for a in s.apertures}
    openings |= {h.name for s in scene.surfaces for h in s.holes if h.name is not None}
    owner: dict[str, str] = {}
    seen_groups: dict[str, int] = {}
    for g, group in enumerate(annual.shade_groups):
        where = ("annual", "shade_groups", g)
        if group.name in seen_groups:
            raise field_error((*where, "name"), f"duplicate name {group.name!r}")
        seen_groups[group.name] = g
        if group.closed_material is not None:
            m = scene.materials.get(group.closed_material)
            if m is None:
                raise field_error((*where, "closed_material"), f"unknown material {group.closed_material!r}")
            if m.transmittance <= 0:
                raise field_error((*where, "closed_material"), f"{group.closed_material!r} transmits nothing")
        for j, name in enumerate(group.openings):
            if name not in openings:
                raise field_error(
                    (*where, "openings", j), f"unknown opening {name!r} (no aperture or hole has that name)"
                )
            if name in owner:
                raise field_error(
                    (*where, "openings", j), f"{name!r} is already in shade group {owner[name]!r}"
                )
            owner[name] = group.name
    sets = {s.name for s in scene.sensors}
    for k, name in enumerate(annual.metrics.leed_spaces or ()):
        if name not in sets:
            raise field_error(("annual", "metrics", "leed_spaces", k), f"unknown sensor set {name!r}")


Scene.model_rebuild()
