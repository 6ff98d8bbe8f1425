"""The geometry artefact — patches, form factors, sensor layouts and gather weights — and
its cache.

These depend on the geometry and the ray settings only, not on reflectances or light
sources, so a run that changes only materials, luminaires or the sky reuses them and pays
only for direct light and the solve. The key is a SHA-256 of exactly what they depend on.
The cache keeps recent artefacts in memory and, given a directory, on disk as ``.npz``
(arrays only, no pickle) — safe to share between processes. An artefact whose form
factors were built in row blocks (service.executors.dask) keeps them in the blocks'
directories (``blocks/<key>/``, ``.npy`` arrays) and names them in its ``.npz``.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import shutil
import tempfile
from collections import OrderedDict
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from . import __version__
from .formfactors import FormFactors, assemble_row_blocks
from .geometry import PlaneFrame
from .patches import Element, PatchSet
from .rays import RayTracer
from .scene import ResolvedSettings, Scene
from .sensors import Gather, GridLayout, SensorLayout

FORMAT = 2


@dataclass(frozen=True)
class GeometryArtefact:
    """Everything that depends on geometry and ray settings alone."""

    key: str
    patches: PatchSet
    form_factors: FormFactors
    layouts: tuple[SensorLayout, ...]
    gather: Gather
    build_seconds: dict
    tracer: RayTracer | None = field(default=None, compare=False, repr=False)
    """The Embree scene of the patches, kept in memory (not saved): built once per artefact."""
    through: object | None = field(default=None, compare=False, repr=False)
    """The glazing-aware tracer (engine.daylight.DaylightScene), in memory only; rebuilt
    from the scene after loading (``engine.pipeline.glazing_tracer``)."""

    def ray_tracer(self) -> RayTracer:
        """The patches' tracer, built on first use (after loading from disk)."""
        if self.tracer is None:
            object.__setattr__(self, "tracer", RayTracer(self.patches.vertices_m, self.patches.triangles))
        return self.tracer


@functools.cache
def engine_source_hash() -> str:
    """SHA-256 of the engine's own source code (every ``engine/**/*.py``, by path and
    content): artefacts computed by other code are never reused, whatever the version
    string says."""
    root = Path(__file__).resolve().parent
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        h.update(path.relative_to(root).as_posix().encode())
        h.update(b"\0")
        h.update(path.read_bytes())
        h.update(b"\0")
    return h.hexdigest()


def geometry_key(scene: Scene, settings: ResolvedSettings) -> str:
    """Hash of what the geometry artefact depends on: the engine's code, the surfaces,
    the sensors, the ray settings and the glazing (rays cross panes with their τ); not the
    other materials' values, not the lights."""
    glazing = {
        k: [m.transmittance, m.transmission_model] for k, m in scene.materials.items() if m.transmittance > 0
    }
    doc = {
        "engine": __version__,
        "engine_source": engine_source_hash(),
        "format": FORMAT,
        "glazing": glazing,
        "surfaces": [s.model_dump(mode="json") for s in scene.surfaces],
        "sensors": [s.model_dump(mode="json") for s in scene.sensors],
        "settings": {
            k: getattr(settings, k)
            for k in ("seed", "patch_size_m", "rays_per_patch", "sensor_rays", "form_factors")
        },
    }
    if settings.form_factors.startswith("hemicube"):  # the resolution matters only to them
        doc["settings"]["hemicube_resolution"] = settings.hemicube_resolution
    text = json.dumps(doc, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


# ------------------------------------------------------------------ (de)serialisation


def _frame_doc(f: PlaneFrame) -> list:
    return [f.origin_m.tolist(), f.u.tolist(), f.v.tolist(), f.normal.tolist()]


def _frame(doc: list) -> PlaneFrame:
    return PlaneFrame(*(np.asarray(x, dtype=float) for x in doc))


def _put_csr(arrays: dict, prefix: str, m: sp.csr_matrix) -> None:
    arrays[f"{prefix}.data"] = m.data
    arrays[f"{prefix}.indices"] = m.indices
    arrays[f"{prefix}.indptr"] = m.indptr
    arrays[f"{prefix}.shape"] = np.asarray(m.shape)


def _get_csr(arrays, prefix: str) -> sp.csr_matrix:
    shape = tuple(int(x) for x in arrays[f"{prefix}.shape"])
    return sp.csr_matrix(
        (arrays[f"{prefix}.data"], arrays[f"{prefix}.indices"], arrays[f"{prefix}.indptr"]), shape=shape
    )


def save_artefact(art: GeometryArtefact, path: Path, ff_blocks: list[Path] | None = None) -> None:
    """Write the artefact to ``path`` (.npz) atomically. ``ff_blocks``: the row-block
    directories (``save_form_factor_block``, in row order, beside ``path`` or below it)
    its form factors were assembled from; the form factors are then not written again,
    the artefact names the blocks and ``load_artefact`` stacks them."""
    arrays: dict[str, np.ndarray] = {}
    for f_ in fields(PatchSet):
        if f_.name != "elements":
            arrays[f"patches.{f_.name}"] = getattr(art.patches, f_.name)
    if ff_blocks is None:
        _put_csr(arrays, "ff", art.form_factors.matrix)
        arrays["ff.escape"] = art.form_factors.escape_fraction
        arrays["ff.back"] = art.form_factors.backface_fraction
        if art.form_factors.transmitted is not None:
            _put_csr(arrays, "ff.transmitted", art.form_factors.transmitted)
    _put_csr(arrays, "gather", art.gather.weights)
    arrays["gather.escape"] = art.gather.escape_fraction
    if art.gather.via_weights is not None:
        _put_csr(arrays, "gather.via", art.gather.via_weights)
    meta = {
        "key": art.key,
        "elements": [
            {
                **{
                    k: getattr(e, k)
                    for k in ("name", "material", "kind", "surface_index", "two_sided", "area_m2")
                },
                "frame": _frame_doc(e.frame),
            }
            for e in art.patches.elements
        ],
        "ff": {"rays": art.form_factors.rays, "method": art.form_factors.method},
        "ff_blocks": None
        if ff_blocks is None
        else [p.relative_to(path.parent).as_posix() for p in ff_blocks],
        "gather_rays": art.gather.rays_per_sensor,
        "layouts": [],
        "build_seconds": art.build_seconds,
    }
    for k, lay in enumerate(art.layouts):
        arrays[f"layout{k}.points"] = lay.points_m
        arrays[f"layout{k}.normals"] = lay.normals
        entry = {"name": lay.name, "grid": None}
        if lay.grid is not None:
            g = lay.grid
            arrays[f"layout{k}.ij"] = g.ij
            entry["grid"] = {
                "surface": g.surface,
                "frame": _frame_doc(g.frame),
                "shape": list(g.shape),
                "spacing_m": g.spacing_m,
                "outline": [o.tolist() for o in g.outline_2d_m],
            }
        meta["layouts"].append(entry)
    arrays["meta"] = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
    _write_npz(arrays, path)


def _write_npz(arrays: dict[str, np.ndarray], path: Path) -> None:
    """``arrays`` to ``path`` (.npz, uncompressed) whole or not at all: written beside it,
    then moved into place (a reader, or a writer of the same content, never sees half)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            np.savez(fh, **arrays)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


BLOCK_ARRAYS = ("escape", "back", "ff.data", "ff.indices", "ff.indptr", "ff.shape")
"""The arrays of a row-block directory (``.npy`` each); ``ff.transmitted.*`` when it has them."""


def save_form_factor_block(ff: FormFactors, path: Path) -> None:
    """One row block of form factors (``hemisphere_form_factors(..., rows=)``: its rows
    only, every column) to the directory ``path``: one ``.npy`` per array (so a reader can
    map them instead of reading them into fresh memory) and ``meta.json``, written in a
    directory beside it and renamed into place, so the block is there whole or not at
    all. A block is a pure function of the scene and its rows: when another attempt has
    put it there first, this copy (the same bytes) is dropped."""
    arrays: dict[str, np.ndarray] = {"escape": ff.escape_fraction, "back": ff.backface_fraction}
    _put_csr(arrays, "ff", ff.matrix)
    if ff.transmitted is not None:
        _put_csr(arrays, "ff.transmitted", ff.transmitted)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=path.parent, prefix=f".{path.name}."))
    try:
        for name, a in arrays.items():
            np.save(tmp / f"{name}.npy", np.ascontiguousarray(a), allow_pickle=False)
        (tmp / "meta.json").write_text(json.dumps({"rays": ff.rays, "method": ff.method}), "utf-8")
        try:
            os.replace(tmp, path)
        except OSError:  # another attempt's block is there already (a non-empty directory)
            if not path.is_dir():
                raise
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def load_form_factor_block(path: Path) -> FormFactors:
    """A row block written by ``save_form_factor_block``, its arrays mapped from the files
    (read-only; pages come from the file when touched, nothing is copied here)."""
    meta = json.loads((path / "meta.json").read_text("utf-8"))
    names = [*BLOCK_ARRAYS] + (
        [f"ff.transmitted.{k}" for k in ("data", "indices", "indptr", "shape")]
        if (path / "ff.transmitted.shape.npy").exists()
        else []
    )
    z = {name: np.load(path / f"{name}.npy", mmap_mode="r", allow_pickle=False) for name in names}
    return FormFactors(
        _get_csr(z, "ff"),
        z["escape"],
        z["back"],
        meta["rays"],
        meta["method"],
        _get_csr(z, "ff.transmitted") if "ff.transmitted.shape" in z else None,
    )


def load_artefact(path: Path) -> GeometryArtefact:
    """Read an artefact written by ``save_artefact``."""
    with np.load(path, allow_pickle=False) as z:
        meta = json.loads(bytes(z["meta"]).decode())
        elements = tuple(
            Element(
                **{k: e[k] for k in ("name", "material", "kind", "surface_index", "two_sided", "area_m2")},
                frame=_frame(e["frame"]),
            )
            for e in meta["elements"]
        )
        patches = PatchSet(
            **{f.name: z[f"patches.{f.name}"] for f in fields(PatchSet) if f.name != "elements"},
            elements=elements,
        )
        if meta.get("ff_blocks"):
            ff = assemble_row_blocks(load_form_factor_block(path.parent / b) for b in meta["ff_blocks"])
            if (ff.rays, ff.method, ff.matrix.shape[0]) != (
                meta["ff"]["rays"],
                meta["ff"]["method"],
                patches.n_patches,
            ):
                raise ValueError(f"row blocks of {path.name} do not match it")
        else:
            ff = FormFactors(
                _get_csr(z, "ff"),
                z["ff.escape"],
                z["ff.back"],
                meta["ff"]["rays"],
                meta["ff"]["method"],
                _get_csr(z, "ff.transmitted") if "ff.transmitted.shape" in z else None,
            )
        gather = Gather(
            _get_csr(z, "gather"),
            z["gather.escape"],
            meta["gather_rays"],
            _get_csr(z, "gather.via") if "gather.via.shape" in z else None,
        )
        layouts = []
        for k, entry in enumerate(meta["layouts"]):
            grid = None
            if entry["grid"] is not None:
                g = entry["grid"]
                grid = GridLayout(
                    g["surface"],
                    _frame(g["frame"]),
                    z[f"layout{k}.ij"],
                    tuple(g["shape"]),
                    g["spacing_m"],
                    [np.asarray(o, dtype=float) for o in g["outline"]],
                )
            layouts.append(SensorLayout(entry["name"], z[f"layout{k}.points"], z[f"layout{k}.normals"], grid))
    return GeometryArtefact(meta["key"], patches, ff, tuple(layouts), gather, meta["build_seconds"])


class GeometryCache:
    """Recent geometry artefacts in memory (LRU), and on disk when given a directory."""

    def __init__(self, directory: Path | str | None = None, max_items: int = 8):
        self.directory = Path(directory) if directory is not None else None
        self.max_items = max_items
        self._items: OrderedDict[str, GeometryArtefact] = OrderedDict()
        self._extra: OrderedDict[str, object] = OrderedDict()
        self.hits = 0
        self.misses = 0

    def _path(self, key: str) -> Path | None:
        return self.directory / f"{key}.npz" if self.directory is not None else None

    def get(self, key: str) -> GeometryArtefact | None:
        if key in self._items:
            self._items.move_to_end(key)
            self.hits += 1
            return self._items[key]
        path = self._path(key)
        if path is not None and path.exists():
            try:
                art = load_artefact(path)
            except (OSError, ValueError, KeyError, json.JSONDecodeError):
                path.unlink(missing_ok=True)  # a damaged entry is rebuilt
            else:
                self._remember(art)
                self.hits += 1
                return art
        self.misses += 1
        return None

    def put(self, art: GeometryArtefact, ff_blocks: list[Path] | None = None) -> None:
        """Keep ``art`` (and write it, given a directory); ``ff_blocks``: the row-block
        directories its form factors came from (``save_artefact``), kept as its form
        factors on disk."""
        self._remember(art)
        path = self._path(art.key)
        if path is not None:
            save_artefact(art, path, ff_blocks)

    def block_path(self, key: str, block: int, blocks: int) -> Path:
        """The directory of row block ``block`` of ``blocks`` of the artefact ``key``'s
        form factors (``save_form_factor_block``), written by a split build's block task
        and kept as the artefact's form factors on disk (``save_artefact(ff_blocks=)``);
        needs a cache directory."""
        if self.directory is None:
            raise ValueError("row-block files need a cache directory")
        return self.directory / "blocks" / key / f"{block:05d}-of-{blocks:05d}"

    def get_extra(self, key: str):
        """A derived, in-memory-only item (direct light, the arrival operator) or None."""
        if key in self._extra:
            self._extra.move_to_end(key)
            return self._extra[key]
        return None

    def put_extra(self, key: str, value) -> None:
        self._extra[key] = value
        self._extra.move_to_end(key)
        while len(self._extra) > 4 * self.max_items:
            self._extra.popitem(last=False)

    def _remember(self, art: GeometryArtefact) -> None:
        self._items[art.key] = art
        self._items.move_to_end(art.key)
        while len(self._items) > self.max_items:
            self._items.popitem(last=False)
