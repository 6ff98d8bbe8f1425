"""Scene photometric luminaires → point sources (engine.luminaires)."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from engine.direct import point_source_illuminance_lx
from engine.errors import PhotometryError
from engine.luminaires import (
    five_times_divisions,
    luminaire_distribution,
    luminaire_report,
    photometric_sources,
    reference_distance_m,
)
from engine.photometry import lambertian, write_ies
from engine.scene import Scene

from .photometry.builders import read_text


class _NoOcclusion:
    def occluded(self, origins, targets):
        return np.zeros(len(origins), dtype=bool)


def _scene(luminaires, files=None):
    return Scene.model_validate(
        {
            "materials": {"black": {"reflectance": 0.0}},
            "surfaces": [
                {
                    "name": "floor",
                    "material": "black",
                    "vertices": [[-10, -10, 0], [10, -10, 0], [10, 10, 0], [-10, 10, 0]],
                }
            ],
            "photometric_files": files or {},
            "luminaires": luminaires,
        }
    )


def _lum(**kw):
    base = {"type": "photometric", "name": "L", "position": [0, 0, 3]}
    base.update(kw)
    return base


def test_maintenance_and_flux_rescale():
    iso = read_text("isotropic_c_2002.ies")  # Φ = 4π·100 lm
    s = _scene(
        [_lum(ies=iso, maintenance_factor=0.8), _lum(name="M", ies=iso, flux_lm=2000, maintenance_factor=0.5)]
    )
    assert_allclose(
        luminaire_distribution(s, s.luminaires[0]).total_flux_lm(), 0.8 * 4 * np.pi * 100, rtol=1e-9
    )
    assert_allclose(luminaire_distribution(s, s.luminaires[1]).total_flux_lm(), 1000, rtol=1e-9)


def test_file_reference_and_report():
    s = _scene(
        [_lum(file="a"), _lum(name="B", file="a", position=[1, 0, 3])],
        files={"a": {"ldt": read_text("lambertian_isym1.ldt")}},
    )
    reports = [luminaire_report(s, lum) for lum in s.luminaires]
    for r in reports:  # Φ = 2000 lm (closed form, see generate.py), 20 W
        assert_allclose(r["flux_lm"], 2000, rtol=5e-3)
        assert r["input_power_w"] == 20.0
        assert_allclose(r["efficacy_lm_w"], 100, rtol=5e-3)


def test_lambertian_photometric_point_law():
    # I₀ = 1000 cd, 3 m above a black floor: E(nadir) = I₀/h² = 111.11 lx and
    # E = I₀ cos⁴θ / h² at offsets (point-source law, issue 4), within 0.5 %.
    s = _scene([_lum(ies=write_ies(lambertian(1000.0)))])
    (src,) = photometric_sources(s, s.luminaires[0])
    x = np.array([0.0, 1.0, 2.0, 3.0, 5.0])
    pts = np.column_stack([x, np.zeros_like(x), np.zeros_like(x)])
    e = point_source_illuminance_lx(src, pts, np.tile([0, 0, 1.0], (5, 1)), _NoOcclusion(), 1e-6)
    cos = 3 / np.sqrt(9 + x**2)
    assert_allclose(e[0], 111.11, rtol=5e-3)
    assert_allclose(e, 1000 * cos**4 / 9, rtol=5e-3)


def test_spin_rotates_the_floor_pattern():
    # Rotating an asymmetric Type C luminaire by 90° rotates its illuminance pattern.
    text = read_text("asym_c_2019.ies")
    s = _scene([_lum(ies=text), _lum(name="R", ies=text, spin_deg=90)])
    rng = np.random.default_rng(7)
    pts = np.column_stack([rng.uniform(-4, 4, (100, 2)), np.zeros(100)])
    rot = np.column_stack([pts[:, 1], -pts[:, 0], pts[:, 2]])
    n = np.tile([0, 0, 1.0], (100, 1))
    (a,) = photometric_sources(s, s.luminaires[0])
    (b,) = photometric_sources(s, s.luminaires[1])
    e_b = point_source_illuminance_lx(b, pts, n, _NoOcclusion(), 1e-6)
    e_a = point_source_illuminance_lx(a, rot, n, _NoOcclusion(), 1e-6)
    assert_allclose(e_b, e_a, rtol=1e-9)


def test_five_times_rule_subdivision_keeps_flux():
    # cos⁴ file: 1.2 m × 0.6 m opening; 2 m above the floor → ceil(5·1.2/2) × ceil(5·0.6/2)
    assert five_times_divisions(1.2, 0.6, 2.0) == (3, 2)
    assert five_times_divisions(0.1, 0.1, 2.0) == (1, 1)
    s = _scene([_lum(ies=read_text("cos4_c_1995.ies"), position=[0, 0, 2])])
    assert reference_distance_m(s, [0, 0, 2], [0, 0, -1]) == pytest.approx(2.0)
    sources = photometric_sources(s, s.luminaires[0])
    assert len(sources) == 6
    assert_allclose(sum(x.flux_lm for x in sources), 2 * np.pi * 500 / 5, rtol=5e-3)
    xs = sorted({round(float(x.position_m[0]), 6) for x in sources})
    assert_allclose(xs, [-0.4, 0.0, 0.4], atol=1e-9)  # length along C0 = +x


def test_malformed_file_names_the_luminaire_and_line():
    bad = read_text("isotropic_c_2002.ies").replace("TILT=NONE", "TILT=x.tlt")
    s = _scene([_lum(ies=bad)])
    with pytest.raises(PhotometryError) as info:
        photometric_sources(s, s.luminaires[0])
    assert info.value.line == 4 and "'L'" in str(info.value)


def test_ies_and_ldt_of_one_distribution_light_a_room_alike():
    # asym_c_2019.ies and asym_isym0.ldt hold the same analytic distribution
    # (I = 300 cos γ (1 + 0.5 cos C + 0.3 sin C), see tests/data/photometry/generate.py);
    # in a furnished-free grey room the full solution (direct + interreflection) agrees
    from engine.pipeline import simulate
    from engine.rooms import box_surfaces

    def room(kind, text):
        return Scene.model_validate(
            {
                "materials": {"wall": {"reflectance": 0.5}},
                "surfaces": box_surfaces(4.0, 4.0, 3.0),
                "luminaires": [_lum(position=[2.0, 2.0, 2.9], spin_deg=30.0, **{kind: text})],
                "sensors": [
                    {"name": "g", "type": "grid", "surface": "floor", "height_m": 0.8, "spacing_m": 0.5}
                ],
                "settings": {"quality": "draft"},
            }
        )

    ies = simulate(room("ies", read_text("asym_c_2019.ies")))
    ldt = simulate(room("ldt", read_text("asym_isym0.ldt")))
    assert_allclose(ldt.sensors[0].illuminance_lx, ies.sensors[0].illuminance_lx, rtol=0.01)
    assert ldt.energy.emitted_lm == pytest.approx(ies.energy.emitted_lm, rel=0.01)
    assert abs(ies.energy.balance_error) < 0.005
