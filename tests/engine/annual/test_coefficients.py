"""Daylight coefficients by radiosity (engine/annual/coefficients.py; docs/annual.md,
"Daylight coefficients") against independent point-in-time runs of the same room.

The reference is ``engine.pipeline.simulate`` under the same sky. The system is linear
in its sources (docs/design.md, "The method"), so a sky vector through the coefficients
must reproduce it: at the same seed up to the sky's discretisation into patches (the
coefficients bin the very rays the point-in-time run weights by L(ω)), and at other seeds
within their noise, σ estimated from the spread over seeds.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from engine.annual import coefficients as coefficients_module
from engine.annual.coefficients import daylight_coefficients
from engine.annual.perez_vector import patch_mean_luminance_cd_m2, patch_quadrature, perez_sky_vectors
from engine.annual.weather import read_epw, sun_positions, weather_from_arrays
from engine.errors import CancelledError, SceneError
from engine.pipeline import simulate
from engine.rooms import sidelit_office
from engine.scene import load_scene
from engine.sky import reinhart_patch_bounds_deg
from engine.sky.cie import CIE_OVERCAST_HORIZONTAL_FACTOR, cie_overcast_relative_luminance

from .test_weather import CHICAGO_EPW, needs_chicago

E_H = 10000.0
RHO_G = 0.2
UNIFORM = {"type": "uniform", "horizontal_illuminance_lx": E_H, "ground_reflectance": RHO_G}
OVERCAST = {"type": "cie_overcast", "horizontal_illuminance_lx": E_H, "ground_reflectance": RHO_G}
SEEDS = range(1, 9)  # independent point-in-time runs for σ
# Student t quantile of the one-sided 3σ normal tail (0.135 %) for the 7 degrees of
# freedom of a standard deviation from 8 seeds: the per-sensor "3σ" bound
T_3SIGMA = float(stats.t.ppf(stats.norm.cdf(3.0), len(SEEDS) - 1))


def room(sky: dict | None = UNIFORM, seed: int = 0, wall_reflectance: float = 0.5) -> dict:
    """A 4 × 5 × 3 m office (draft patches) with a south window and an east window, a
    desk, and a 0.5 m workplane grid (63 points)."""
    doc = sidelit_office(
        width_m=4.0, depth_m=5.0, window=(0.5, 0.9, 3.5, 2.2), sky=sky, quality="draft", desks=1
    )
    east = next(s for s in doc["surfaces"] if s["name"] == "east wall")
    east["apertures"] = [
        {
            "name": "east window",
            "material": "glass",
            "vertices": [[4, 1.5, 1.0], [4, 3.5, 1.0], [4, 3.5, 2.0], [4, 1.5, 2.0]],
        }
    ]
    doc["sensors"] = doc["sensors"][:1]
    doc["settings"]["seed"] = seed
    doc["materials"]["wall"]["reflectance"] = wall_reflectance
    return doc


def point_in_time_lx(sky: dict, seed: int) -> np.ndarray:
    sol = simulate(load_scene(room(sky, seed)))
    return np.concatenate([s.illuminance_lx for s in sol.sensors])


def uniform_vector(n_patches: int) -> np.ndarray:
    """All patches L = E_h / π, the ground ρ_g π L / π = ρ_g L (docs/design.md, ground)."""
    v = np.full(n_patches + 1, E_H / np.pi)
    v[-1] = RHO_G * E_H / np.pi
    return v


def overcast_vector(mf: int) -> np.ndarray:
    """Patch means of the CIE overcast sky L_z (1 + 2 sin α)/3 with E_h = (7π/9) L_z (Moon
    & Spencer 1942; CIE S 011), and the ground ρ_g E_h / π."""
    lz = E_H / CIE_OVERCAST_HORIZONTAL_FACTOR
    sky = patch_mean_luminance_cd_m2(lambda d: lz * cie_overcast_relative_luminance(d), patch_quadrature(mf))
    return np.append(sky, RHO_G * E_H / np.pi)


@pytest.fixture(scope="module")
def scene():
    return load_scene(room())


@pytest.fixture(scope="module")
def coefficients(scene):
    return {mf: daylight_coefficients(scene, subdivision=mf) for mf in (1, 4)}


@pytest.fixture(scope="module")
def runs():
    """Point-in-time illuminance [lx] (seeds, sensors) at seed 0 and SEEDS."""
    return {
        name: np.array([point_in_time_lx(sky, s) for s in (0, *SEEDS)])
        for name, sky in (("uniform", UNIFORM), ("overcast", OVERCAST))
    }


def within_seed_noise(e: np.ndarray, others: np.ndarray) -> np.ndarray:
    """|e − mean| / (s √(1 + 1/K)) per sensor: e (at seed 0) against K runs at other seeds,
    s their per-sensor standard deviation (Student t with K − 1 degrees of freedom)."""
    k = len(others)
    return np.abs(e - others.mean(axis=0)) / (others.std(axis=0, ddof=1) * np.sqrt(1 + 1 / k))


def test_shapes_groups_and_sensor_sets(coefficients, scene):
    dc = coefficients[1]
    assert dc.groups == ("",) and dc.subdivision == 1
    assert dc.sensor_lx_per_cd_m2.shape == (1, 63, 146)
    assert dc.patch_directions.shape == (145, 3) and dc.patch_solid_angles_sr.shape == (145,)
    assert dc.sensor_names == ("df grid",) and dc.sensor_slices == {"df grid": slice(0, 63)}
    assert dc.exitance_per_cd_m2 is None
    assert coefficients[4].sensor_lx_per_cd_m2.shape == (1, 63, 2306)
    assert (dc.sensor_lx_per_cd_m2 >= 0).all()


@pytest.mark.parametrize("mf", [1, 4])
def test_uniform_sky_vector_reproduces_point_in_time_at_the_same_seed(coefficients, runs, mf):
    # the same rays, points and seeds, binned by patch: for a uniform sky the bins add up
    # to the point-in-time sum exactly, and the solves agree to their tolerance (1e-6)
    e = coefficients[mf].total @ uniform_vector(coefficients[mf].n_patches)
    np.testing.assert_allclose(e, runs["uniform"][0], rtol=1e-5)


@pytest.mark.parametrize("mf", [1, 4])
def test_uniform_sky_vector_within_noise_of_other_seeds(coefficients, runs, mf):
    e = coefficients[mf].total @ uniform_vector(coefficients[mf].n_patches)
    others = runs["uniform"][1:]
    assert within_seed_noise(e, others).max() <= T_3SIGMA
    # and the mean over the workplane within 3 σ of its seed-to-seed spread
    means = others.mean(axis=1)
    assert abs(e.mean() - means.mean()) <= 3 * means.std(ddof=1) * np.sqrt(1 + 1 / len(means))


@pytest.mark.parametrize("mf", [1, 4])
def test_cie_overcast_sky_within_noise_of_point_in_time_runs(coefficients, runs, mf):
    e = coefficients[mf].total @ overcast_vector(mf)
    others = runs["overcast"][1:]
    assert within_seed_noise(e, others).max() <= T_3SIGMA
    means = others.mean(axis=1)
    assert abs(e.mean() - means.mean()) <= 3 * means.std(ddof=1) * np.sqrt(1 + 1 / len(means))


def test_mf1_and_mf4_converge_for_a_smooth_sky(coefficients, runs):
    # At the same seed the only difference from the point-in-time run is the sky held
    # constant over each patch (its patch mean). That error shrinks with the patches:
    # measured 1.4 % (MF 1) and 0.35 % (MF 4) at worst over the workplane, and both
    # subdivisions agree with each other to the MF 1 error.
    ref = runs["overcast"][0]
    e1 = coefficients[1].total @ overcast_vector(1)
    e4 = coefficients[4].total @ overcast_vector(4)
    err1 = np.abs(e1 / ref - 1).max()
    err4 = np.abs(e4 / ref - 1).max()
    assert err4 < 0.5 * err1
    assert err1 < 0.02 and err4 < 0.005
    assert np.abs(e4 / e1 - 1).max() < 0.02
    assert abs(e4.mean() / ref.mean() - 1) < 1e-3  # the patch errors cancel over the plane


@needs_chicago
def test_perez_overcast_hour_of_the_chicago_year(scene, coefficients):
    # An overcast Chicago hour (record 1045: 13 February, E_dh = 26,900 lx, no direct sun,
    # Perez bin 1; EPW fields 18-19): its Perez sky vector at MF 4 through the coefficients
    # against a point-in-time Perez sky of the same hour and sun, same seed: within the
    # patch discretisation found for the CIE overcast sky (0.5 %).
    w = read_epw(CHICAGO_EPW)
    k = 1045
    assert w.direct_normal_illuminance_lx[k] == 0.0 and w.diffuse_horizontal_illuminance_lx[k] == 26900.0
    one = weather_from_arrays(
        [str(np.datetime_as_string(w.hour_end_utc[k])) + "+00:00"],
        latitude_deg=w.site.latitude_deg,
        longitude_deg=w.site.longitude_deg,
        elevation_m=w.site.elevation_m,
        utc_offset_h=w.site.utc_offset_h,
        direct_normal_illuminance_lx=[0.0],
        diffuse_horizontal_illuminance_lx=[26900.0],
    )
    sun = sun_positions(one)
    vec = perez_sky_vectors(one, sun, ground_reflectance=RHO_G, subdivision=4)
    assert vec.clearness_bin[0] == 1
    sky = {
        "type": "perez",
        "direct_normal_illuminance_lx": 0.0,
        "diffuse_horizontal_illuminance_lx": 26900.0,
        "sun_altitude_deg": float(sun.altitude_deg[0]),
        "sun_azimuth_deg": float(sun.azimuth_deg[0]),
        "day_of_year": int(sun.day_of_year[0]),  # the Perez brightness's extraterrestrial E
        "ground_reflectance": RHO_G,
    }
    ref = point_in_time_lx(sky, 0)
    e = coefficients[4].total @ vec.luminance_cd_m2[0]
    np.testing.assert_allclose(e, ref, rtol=5e-3)


def test_window_groups_split_the_whole(scene, coefficients):
    dc = daylight_coefficients(scene, subdivision=1, window_groups={"south": ["window"]})
    assert dc.groups == ("south", "")
    whole = coefficients[1].total
    np.testing.assert_allclose(dc.sensor_lx_per_cd_m2.sum(axis=0), whole, rtol=0, atol=1e-5 * whole.max())
    # geometry: a south window (outward normal −y) shows no patch of the northern half of
    # the sky, an east window (+x) none of the western half -- not even by interreflection,
    # since all light of a group enters through its openings
    b = reinhart_patch_bounds_deg(1)
    north = np.flatnonzero((b[:, 2] >= -90) & (b[:, 3] <= 90) & (b[:, 1] < 90))
    west = np.flatnonzero((b[:, 2] >= 180) & (b[:, 3] <= 360))
    south_c, east_c = dc.group("south"), dc.group("")
    assert (south_c[:, north] == 0).all() and (east_c[:, west] == 0).all()
    south_half = np.flatnonzero((b[:, 2] >= 90) & (b[:, 3] <= 270))
    east_half = np.flatnonzero((b[:, 2] >= 0) & (b[:, 3] <= 180))
    assert (south_c[:, south_half].sum(axis=1) > 0).all() and (east_c[:, east_half].sum(axis=1) > 0).all()


def test_forward_adjoint_lu_and_jacobi_solves_agree(scene, coefficients, runs, monkeypatch):
    # MF 4 with 63 sensors < 2306 columns solves the adjoint system; with exitances the
    # forward one (one column per patch); small scenes factorise A once (dense LU), large
    # ones iterate (block Jacobi, forced here): the same coefficients to the solvers'
    # tolerance (1e-6), and the exitance of a uniform sky is the point-in-time run's
    # (same seed, its own Jacobi solve)
    adj = coefficients[4]
    assert adj.solve == "adjoint, dense LU"
    fwd = daylight_coefficients(scene, subdivision=4, with_exitance=True)
    assert fwd.solve == "forward, dense LU" and fwd.exitance_per_cd_m2.dtype == np.float32
    atol = 1e-5 * adj.sensor_lx_per_cd_m2.max()
    np.testing.assert_allclose(fwd.sensor_lx_per_cd_m2, adj.sensor_lx_per_cd_m2, rtol=0, atol=atol)
    monkeypatch.setattr(coefficients_module, "DENSE_LU_MAX_PATCHES", 0)
    adj_j = daylight_coefficients(scene, subdivision=4)
    fwd_j = daylight_coefficients(scene, subdivision=1, with_exitance=True)
    assert adj_j.solve == "adjoint, block Jacobi" and fwd_j.solve == "forward, block Jacobi"
    np.testing.assert_allclose(adj_j.sensor_lx_per_cd_m2, adj.sensor_lx_per_cd_m2, rtol=0, atol=atol)
    np.testing.assert_allclose(
        fwd_j.sensor_lx_per_cd_m2, coefficients[1].sensor_lx_per_cd_m2, rtol=0, atol=atol
    )
    sol = simulate(load_scene(room(UNIFORM, 0)))
    for dc in (fwd, fwd_j):
        b = dc.exitance_per_cd_m2[0].astype(float) @ uniform_vector(dc.n_patches)
        np.testing.assert_allclose(b, sol.exitance_lm_m2, rtol=1e-4, atol=1e-4 * sol.exitance_lm_m2.max())


def test_cache_hit_and_invalidation(tmp_path):
    first = daylight_coefficients(load_scene(room()), cache_dir=tmp_path)
    assert not first.cache_hit
    again = daylight_coefficients(load_scene(room(sky=OVERCAST)), cache_dir=tmp_path)  # the sky: no matter
    assert again.cache_hit and again.key == first.key
    np.testing.assert_array_equal(again.sensor_lx_per_cd_m2, first.sensor_lx_per_cd_m2)
    assert again.sensor_slices == first.sensor_slices and again.groups == first.groups
    brighter = daylight_coefficients(load_scene(room(wall_reflectance=0.6)), cache_dir=tmp_path)
    assert not brighter.cache_hit and brighter.key != first.key
    assert (brighter.total[:, :-1].sum(axis=1) > first.total[:, :-1].sum(axis=1)).all()
    grouped = daylight_coefficients(load_scene(room()), window_groups={"s": ["window"]}, cache_dir=tmp_path)
    assert not grouped.cache_hit and grouped.key != first.key
    mf2 = daylight_coefficients(load_scene(room()), subdivision=2, cache_dir=tmp_path)
    assert not mf2.cache_hit and mf2.sensor_lx_per_cd_m2.shape[-1] == 578


def test_progress_and_cancel(scene):
    seen = []
    daylight_coefficients(scene, subdivision=2, progress=lambda stage, f: seen.append((stage, f)))
    ours = [f for stage, f in seen if stage == "sky patches"]
    assert ours[0] == 0.0 and ours[-1] == 1.0 and len(ours) > 5
    assert (np.diff(ours) >= 0).all()
    calls = []

    def cancel():
        calls.append(1)
        return len(calls) > 3

    with pytest.raises(CancelledError):
        daylight_coefficients(scene, subdivision=2, cancel=cancel)


def test_bad_window_groups_and_subdivisions(scene):
    with pytest.raises(SceneError, match="not an opening") as err:
        daylight_coefficients(scene, window_groups={"south": ["no such window"]})
    assert err.value.path == ("window_groups", "south")
    with pytest.raises(SceneError, match="already in window group 'a'"):
        daylight_coefficients(scene, window_groups={"a": ["window"], "b": ["window"]})
    with pytest.raises(SceneError, match="at least one opening"):
        daylight_coefficients(scene, window_groups={"a": []})
    with pytest.raises(SceneError, match="non-empty name"):
        daylight_coefficients(scene, window_groups={"": ["window"]})
    for mf in (0, 2.5, True):
        with pytest.raises(ValueError, match="mf"):
            daylight_coefficients(scene, subdivision=mf)


def test_single_precision_lu_matches_a_double_precision_solve(scene):
    # The dense LU is float32 (coefficients.DENSE_LU_DTYPE). A = I − ρK is well
    # conditioned (ρ < 1), so its solutions stay within float32's rounding times a small
    # condition number of float64's: against SuperLU in float64 on the same system, the
    # gathered indirect light of every column within 1e-6 of the largest (the
    # point-in-time solver's own relative tolerance); measured 4.1e-8.
    import scipy.sparse.linalg as sla

    from engine.pipeline import build_geometry, material_arrays
    from engine.solve import system_matrix

    settings = scene.settings.resolved()
    art = build_geometry(scene, settings)
    rho, _ = material_arrays(scene, art.patches)
    arrival = art.form_factors.arrival_operator(art.patches.area_m2)
    e0 = sp_random(art.patches.n_patches, 12)
    indirect, _, how = coefficients_module.solve_columns(arrival, rho, [e0], art.gather.weights, settings)
    assert how == "forward, dense LU"
    exact = sla.spsolve(system_matrix(arrival, rho).tocsc(), rho[:, None] * e0.toarray())
    want = art.gather.weights @ exact
    assert np.abs(indirect[0] - want).max() <= 1e-6 * np.abs(want).max()


def test_dense_lu_is_factorised_once_per_system_in_a_shared_cache(scene, monkeypatch):
    # The sky coefficients and the annual sun solve the same system A = I − ρK: given one
    # in-memory GeometryCache and the geometry's key, the second solve reuses the first's
    # factorisation (the same numbers), while another ρ (another system) factorises anew.
    from engine.cache import GeometryCache
    from engine.pipeline import build_geometry, material_arrays

    settings = scene.settings.resolved()
    art = build_geometry(scene, settings)
    rho, _ = material_arrays(scene, art.patches)
    arrival = art.form_factors.arrival_operator(art.patches.area_m2)
    e0 = [sp_random(art.patches.n_patches, 5)]
    calls = []
    real = coefficients_module.scipy.linalg.lu_factor
    monkeypatch.setattr(
        coefficients_module.scipy.linalg, "lu_factor", lambda *a, **k: calls.append(1) or real(*a, **k)
    )
    cache = GeometryCache()
    solve = coefficients_module.solve_columns
    first, _, _ = solve(arrival, rho, e0, art.gather.weights, settings, cache=cache, cache_key=art.key)
    again, _, _ = solve(arrival, rho, e0, art.gather.weights, settings, cache=cache, cache_key=art.key)
    assert len(calls) == 1
    np.testing.assert_array_equal(again, first)
    solve(arrival, 0.5 * rho, e0, art.gather.weights, settings, cache=cache, cache_key=art.key)
    alone, _, _ = solve(arrival, rho, e0, art.gather.weights, settings)
    assert len(calls) == 3
    np.testing.assert_array_equal(alone, first)


def test_adjoint_solution_is_solved_once_for_the_sky_and_the_sun(scene, monkeypatch):
    # With fewer sensors than columns both the sky coefficients and the annual sun need only
    # Y = A^-T G^T (coefficients.adjoint_gather): given one in-memory GeometryCache, the sun
    # (engine.annual.sun.reflected_at_sensors) reuses the coefficients' Y, one triangular
    # solve in all, and both give the numbers of solving alone, bit for bit; the chunked
    # path (sensors a few at a time, as for memory) agrees to float32's rounding.
    from engine.annual.sun import reflected_at_sensors
    from engine.cache import GeometryCache
    from engine.pipeline import build_geometry, material_arrays

    settings = scene.settings.resolved()
    art = build_geometry(scene, settings)
    rho, _ = material_arrays(scene, art.patches)
    arrival = art.form_factors.arrival_operator(art.patches.area_m2)
    n, s = art.patches.n_patches, art.gather.weights.shape[0]
    sky_e0, sun_e0 = [sp_random(n, s + 20)], [sp_random(n, s + 5)]
    calls = []
    real = coefficients_module.scipy.linalg.lu_solve
    monkeypatch.setattr(
        coefficients_module.scipy.linalg, "lu_solve", lambda *a, **k: calls.append(1) or real(*a, **k)
    )
    cache = GeometryCache()
    sky, _, how = coefficients_module.solve_columns(
        arrival, rho, sky_e0, art.gather.weights, settings, cache=cache, cache_key=art.key
    )
    assert how == "adjoint, dense LU"
    sun = reflected_at_sensors(art, rho, sun_e0, settings, cache=cache)
    assert len(calls) == 1
    sky_alone, _, _ = coefficients_module.solve_columns(arrival, rho, sky_e0, art.gather.weights, settings)
    sun_alone = reflected_at_sensors(art, rho, sun_e0, settings)
    assert len(calls) == 3
    np.testing.assert_array_equal(sky, sky_alone)
    np.testing.assert_array_equal(sun, sun_alone)
    chunked, _, _ = coefficients_module.solve_columns(
        arrival, rho, sky_e0, art.gather.weights, settings, memory_bytes=8 * 6 * n * 10
    )
    assert np.abs(chunked - sky).max() <= 1e-6 * np.abs(sky).max()


def sp_random(n: int, columns: int):
    """A seeded sparse (n, columns) right-hand side E₀ [lx]."""
    import scipy.sparse as sp

    return sp.random(n, columns, density=0.3, random_state=np.random.default_rng(3), format="csr") * 1000.0
