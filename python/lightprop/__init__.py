"""lightprop for Python: render scenes that mix volumes and polygon meshes with light
transport between them (half-angle slicing on wgpu), from notebooks and scripts.

- :class:`Scene`: from a RON file or text, a dict of the RON file's structure, or numpy
  arrays (a density grid with its bounds, meshes as vertex and index arrays).
- :class:`Renderer`: the scene loaded onto the adapter with its pipeline compiled; each
  :meth:`Renderer.render` returns a float32 HDR array (H, W, 3) and the frame's report, and
  the camera and lights can move between frames without loading the volume again.
- :func:`render`, :func:`reference` (the CPU path tracer), :func:`compare` (RMSE, relMSE,
  SSIM, FLIP) and :func:`sweep` (ablation sweeps, returning their rows).

Failures raise :class:`LightpropError` with the message the CLI prints (file, line:column
or field, and what would fix it). docs/python.md has a worked example.
"""

import json as _json
import os as _os
import re as _re
import tempfile as _tempfile
from pathlib import Path as _Path

import numpy as _np


def _quiet_device_select():
    # As the CLI's `quiet_device_select`: with no desktop session, Mesa's Vulkan device-select
    # layer prints two "XDG_RUNTIME_DIR is invalid" errors while adapters are listed; the
    # layer only picks a default device, which wgpu does itself.
    runtime = _os.environ.get("XDG_RUNTIME_DIR")
    no_session = runtime is None or not _os.path.isabs(runtime)
    untouched = "NODEVICE_SELECT" not in _os.environ and "MESA_VK_DEVICE_SELECT" not in _os.environ
    if no_session and untouched:
        _os.environ["NODEVICE_SELECT"] = "1"


_quiet_device_select()

from . import _lightprop  # noqa: E402
from ._lightprop import LightpropError  # noqa: E402

__all__ = [
    "LightpropError",
    "Renderer",
    "Scene",
    "compare",
    "pipelines",
    "reference",
    "render",
    "sweep",
]


def _size(size):
    """(W, H) from an int (square) or a pair."""
    if isinstance(size, (int, _np.integer)):
        size = (int(size), int(size))
    try:
        w, h = size
        w, h = int(w), int(h)
    except (TypeError, ValueError):
        raise LightpropError(f"size {size!r}: give an int or (width, height)") from None
    if not (1 <= w <= 16384 and 1 <= h <= 16384):
        raise LightpropError(f"size ({w}, {h}): each side must be in 1..=16384")
    return (w, h)


def _image(buffer, width, height):
    return _np.frombuffer(buffer, dtype=_np.float32).reshape(height, width, 3)


def _vec3(value, what):
    a = _np.asarray(value, dtype=_np.float64)
    if a.shape != (3,) or not _np.all(_np.isfinite(a)):
        raise LightpropError(f"{what} {value!r}: give three finite numbers")
    return [float(x) for x in a]


class Scene:
    """A validated scene. Build one with :meth:`load`, :meth:`parse`, :meth:`from_dict`,
    :meth:`from_arrays` or :meth:`default`; its fields (``camera``, ``lights``, ``volumes``,
    ``meshes``, ``phase_g``, ``ambient``, ``background``) read as dicts and lists and can be
    assigned, each assignment validated."""

    _FIELDS = ("camera", "lights", "volumes", "meshes", "phase_g", "ambient", "background")

    def __init__(self, inner, files=None):
        self._inner = inner
        # Folders holding the files written for array data; they live as long as the scene.
        self._files = list(files or [])

    @classmethod
    def load(cls, path):
        """Reads a RON scene file (relative paths in it resolve against its folder)."""
        return cls(_lightprop.Scene.load(_os.fspath(path)))

    @classmethod
    def parse(cls, text, name="<text>", base_dir="."):
        """Parses RON scene text; ``name`` appears in messages."""
        return cls(_lightprop.Scene.parse(text, name, _os.fspath(base_dir)))

    @classmethod
    def from_dict(cls, d, name="<dict>", base_dir="."):
        """A scene from a dict of the RON file's structure: enums as one-key dicts
        (``{"Perspective": {"eye": [0, 0, 5], ...}}``), unit variants as strings, vectors as
        lists. A mistake names the field's path."""
        try:
            text = _json.dumps(d, default=_json_default)
        except (TypeError, ValueError) as e:
            raise LightpropError(f"{name}: {e}") from None
        return cls(_lightprop.Scene.from_json(text, name, _os.fspath(base_dir)))

    @classmethod
    def default(cls):
        """The embedded default scene (``lightprop render`` without a scene)."""
        return cls(_lightprop.Scene.default_scene())

    @classmethod
    def from_arrays(cls, camera, lights, density=None, bounds=None, transfer=None,
                    meshes=(), **fields):
        """A scene from numpy arrays: ``density`` (indexed ``[z, y, x]``) in the box
        ``bounds`` with its ``transfer`` function, and ``meshes``, each a dict with
        ``vertices`` (N, 3), ``indices`` (M, 3) and optionally ``material`` and
        ``transform``. ``fields`` sets the others (``phase_g``, ``ambient``, ...)."""
        scene = cls.from_dict({"camera": camera, "lights": lights, **fields}, name="<arrays>")
        if density is not None:
            if bounds is None:
                raise LightpropError("<arrays>: a density grid needs its bounds, "
                                     "e.g. bounds=((-1, -1, -1), (1, 1, 1))")
            scene.add_volume(density, bounds, transfer=transfer)
        for i, m in enumerate(meshes):
            if not isinstance(m, dict) or "vertices" not in m or "indices" not in m:
                raise LightpropError(f"<arrays>: meshes[{i}]: give a dict with `vertices` "
                                     "(N, 3) and `indices` (M, 3)")
            scene.add_mesh(m["vertices"], m["indices"], material=m.get("material"),
                           transform=m.get("transform"))
        return scene

    def _folder(self):
        if not self._files:
            self._files.append(_tempfile.TemporaryDirectory(prefix="lightprop-scene-"))
        return _Path(self._files[0].name)

    def add_volume(self, density, bounds, transfer=None, shading=None, normalize=None):
        """Adds a density grid: a 3D array indexed ``[z, y, x]`` (x varies fastest, as in
        NRRD and raw files) placed in ``bounds`` = ((min x, y, z), (max x, y, z)). Values
        are used as given (``normalize=None``), or mapped onto [0, 1] from their own range
        (``"auto"``) or a window ``(lo, hi)``. ``transfer`` is a dict like the RON file's."""
        a = _np.asarray(density)
        if a.ndim != 3 or a.size == 0:
            raise LightpropError(f"density: shape {a.shape}: give a non-empty 3D array "
                                 "indexed [z, y, x]")
        if not _np.issubdtype(a.dtype, _np.number) or _np.iscomplexobj(a):
            raise LightpropError(f"density: dtype {a.dtype}: give real numbers")
        a = _np.ascontiguousarray(a, dtype="<f4")
        if not _np.all(_np.isfinite(a)):
            raise LightpropError("density: holds NaN or infinite values")
        try:
            lo, hi = bounds["min"], bounds["max"]
        except (TypeError, KeyError, IndexError):
            try:
                lo, hi = bounds
            except (TypeError, ValueError):
                raise LightpropError(f"bounds {bounds!r}: give ((min x, y, z), (max x, y, z))") from None
        volumes = self.volumes
        path = self._folder() / f"volume-{len(volumes)}-{id(a):x}.raw"
        a.tofile(path)
        nz, ny, nx = a.shape
        if normalize is None:
            norm = "TypeRange"
        elif isinstance(normalize, str) and normalize.lower() == "auto":
            norm = "Auto"
        else:
            try:
                w_lo, w_hi = normalize
                norm = {"Window": [float(w_lo), float(w_hi)]}
            except (TypeError, ValueError):
                raise LightpropError(f"normalize {normalize!r}: give None, \"auto\" or (lo, hi)") from None
        volume = {
            "bounds": {"min": _vec3(lo, "bounds min"), "max": _vec3(hi, "bounds max")},
            "data": {"Raw": {"path": str(path), "dims": [nx, ny, nz], "type": "F32",
                             "endian": "Little", "normalize": norm}},
        }
        if transfer is not None:
            volume["transfer"] = transfer
        if shading is not None:
            volume["shading"] = shading
        self.volumes = volumes + [volume]
        return self

    def add_mesh(self, vertices, indices, material=None, transform=None):
        """Adds a triangle mesh: ``vertices`` (N, 3) positions, ``indices`` (M, 3) corners
        (counter-clockwise seen from outside), ``material`` like the RON file's
        (default ``{"albedo": [0.8, 0.8, 0.8]}``) and an optional ``transform``."""
        v = _np.asarray(vertices, dtype=_np.float64)
        f = _np.asarray(indices)
        if v.ndim != 2 or v.shape[1] != 3 or v.shape[0] == 0:
            raise LightpropError(f"vertices: shape {v.shape}: give (N, 3) positions")
        if not _np.all(_np.isfinite(v)):
            raise LightpropError("vertices: hold NaN or infinite values")
        if f.ndim != 2 or f.shape[1] != 3 or f.shape[0] == 0 or not _np.issubdtype(f.dtype, _np.integer):
            raise LightpropError(f"indices: shape {f.shape}, dtype {f.dtype}: give (M, 3) integers")
        bad = _np.argwhere((f < 0) | (f >= v.shape[0]))
        if len(bad):
            t, c = bad[0]
            raise LightpropError(f"indices[{t}, {c}] = {f[t, c]}: the mesh has {v.shape[0]} "
                                 f"vertices (0..{v.shape[0] - 1})")
        meshes = self.meshes
        path = self._folder() / f"mesh-{len(meshes)}-{id(v):x}.ply"
        faces = _np.zeros(f.shape[0], dtype=[("n", "u1"), ("v", "<i4", (3,))])
        faces["n"] = 3
        faces["v"] = f
        header = ("ply\nformat binary_little_endian 1.0\n"
                  f"element vertex {v.shape[0]}\nproperty float x\nproperty float y\n"
                  f"property float z\nelement face {f.shape[0]}\n"
                  "property list uchar int vertex_indices\nend_header\n")
        with open(path, "wb") as out:
            out.write(header.encode("ascii"))
            out.write(_np.ascontiguousarray(v, dtype="<f4").tobytes())
            out.write(faces.tobytes())
        mesh = {"source": {"Ply": str(path)},
                "material": material if material is not None else {"albedo": [0.8, 0.8, 0.8]}}
        if transform is not None:
            mesh["transform"] = transform
        self.meshes = meshes + [mesh]
        return self

    def __getattr__(self, field):
        if field in Scene._FIELDS:
            return _json.loads(self._inner.get(field))
        raise AttributeError(field)

    def __setattr__(self, field, value):
        if field in Scene._FIELDS:
            self._inner.set(field, _json.dumps(value, default=_json_default))
        else:
            object.__setattr__(self, field, value)

    @property
    def name(self):
        """The name messages use (the file, ``<dict>``, ...)."""
        return self._inner.name

    def to_dict(self):
        """The scene as a dict (the structure :meth:`from_dict` reads)."""
        return _json.loads(self._inner.to_json())

    def to_ron(self):
        """The scene as RON text, its relative paths made absolute."""
        return self._inner.to_ron()

    def save(self, path, force=False):
        """Writes the scene as RON (atomically; an existing file only with ``force``).
        Files written for array data live in a temporary folder as long as this object."""
        path = _Path(path)
        if path.exists() and not force:
            raise LightpropError(f"{path}: exists; pass force=True to replace it")
        _write_atomic(path, self.to_ron())
        return path

    def __repr__(self):
        return f"Scene({self.name!r}, {len(self.volumes)} volume(s), {len(self.meshes)} mesh(es))"


def _json_default(o):
    if isinstance(o, _np.ndarray):
        return o.tolist()
    if isinstance(o, _np.generic):
        return o.item()
    if isinstance(o, _Path):
        return str(o)
    raise TypeError(f"{type(o).__name__} is not a scene value")


def _write_atomic(path, text):
    path = _Path(path)
    fd, tmp = _tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent or ".")
    try:
        with _os.fdopen(fd, "w", encoding="utf-8") as out:
            out.write(text)
            out.flush()
            _os.fsync(out.fileno())
        _os.replace(tmp, path)
    except BaseException:
        if _os.path.exists(tmp):
            _os.unlink(tmp)
        raise


def _scene(scene):
    if isinstance(scene, Scene):
        return scene
    if isinstance(scene, dict):
        return Scene.from_dict(scene)
    if isinstance(scene, (str, _os.PathLike)):
        return Scene.load(scene)
    raise LightpropError(f"scene {type(scene).__name__}: give a Scene, a dict or a RON file's path")


def pipelines():
    """The names of the pipelines compiled in (``pipeline=`` takes them, with or without
    ``.ron``)."""
    return [name for name, _ in _lightprop.embedded_pipelines()]


class Renderer:
    """A scene loaded onto the adapter, its pipeline compiled for ``size``: frames render
    without loading the volume again, and ``camera`` and ``lights`` can be assigned between
    them (the same projection and light kinds; the shaders were specialised on them).

    ``pipeline`` is an embedded pipeline's name (:func:`pipelines`), a pipeline file, or
    ``None`` for the default (``mixed_hard`` with meshes, else ``volume_hard``);
    ``pipeline_text`` is a pipeline given as RON text. ``volume_bricks=N`` stores every
    volume in bricks of N voxels a side, a sparse atlas (as ``render --volume-bricks``); by
    default only volumes past the adapter's 3D texture limit are."""

    def __init__(self, scene, pipeline=None, *, pipeline_text=None, size=512, adapter="auto",
                 strict=False, volume_bricks=None):
        self._scene = _scene(scene)
        if pipeline is not None:
            pipeline = _os.fspath(pipeline)
        self._inner = _lightprop.Renderer(self._scene._inner, pipeline, pipeline_text,
                                          _size(size), adapter, strict, volume_bricks)

    def render(self):
        """One frame: (float32 linear radiance (H, W, 3), report dict: per-node ms,
        slices, memory, ...). The GIL is released while it renders."""
        buffer, w, h, report = self._inner.render()
        return _image(buffer, w, h), _json.loads(report)

    @property
    def camera(self):
        return _json.loads(self._inner.scene().get("camera"))

    @camera.setter
    def camera(self, value):
        self._inner.set_camera(_json.dumps(value, default=_json_default))

    def look_at(self, eye, target=None):
        """Moves the camera to ``eye`` (looking at ``target``, default: where it looked)."""
        camera = self.camera
        ((kind, c),) = camera.items()
        c["eye"] = _vec3(eye, "eye")
        if target is not None:
            c["target"] = _vec3(target, "target")
        self.camera = {kind: c}

    @property
    def lights(self):
        return _json.loads(self._inner.scene().get("lights"))

    @lights.setter
    def lights(self, value):
        self._inner.set_lights(_json.dumps(value, default=_json_default))

    def set_pipeline(self, pipeline=None, *, pipeline_text=None):
        """Renders the next frames with another pipeline (an embedded name, a file, or RON
        text), without loading the scene again."""
        if pipeline is not None:
            pipeline = _os.fspath(pipeline)
        self._inner.set_pipeline(pipeline, pipeline_text)

    def set_transfer(self, volume, transfer):
        """Replaces volume ``volume``'s transfer function (a dict as the scene file writes
        it: ``extinction``, ``albedo``, ``density_scale``) for the next frames, without
        loading the grid again."""
        self._inner.set_transfer(int(volume), _json.dumps(transfer, default=_json_default))

    @property
    def scene(self):
        """The scene as the next frame renders it."""
        return Scene(self._inner.scene(), self._scene._files)

    @property
    def pipeline(self):
        return self._inner.pipeline

    @property
    def size(self):
        return self._inner.size

    @property
    def adapter(self):
        return self._inner.adapter


def render(scene, pipeline=None, size=512, *, pipeline_text=None, adapter="auto", strict=False):
    """Renders one frame of ``scene`` (a :class:`Scene`, a dict or a RON file's path):
    (float32 HDR array (H, W, 3), report dict). Keep a :class:`Renderer` to render again."""
    r = Renderer(scene, pipeline, pipeline_text=pipeline_text, size=size, adapter=adapter,
                 strict=strict)
    return r.render()


def reference(scene, size=512, *, mode="single", spp=64, seed=0, time=None,
              target_error=None, max_depth=256, surface_bounces=None):
    """The CPU path tracer's image of ``scene`` (the same optical model): (float32 array
    (H, W, 3), summary dict). ``mode`` ``"single"`` is what the single-scattering pipelines
    converge to, ``"multiple"`` full transport; it stops at ``spp`` samples per pixel, after
    ``time`` seconds, or below ``target_error`` mean relative standard error. With
    ``mode="multiple"``, ``surface_bounces`` bounds the bounces off surfaces per path (0: the
    medium's full multiple scattering, surfaces lit directly only; None: full transport)."""
    buffer, w, h, info = _lightprop.reference(_scene(scene)._inner, _size(size), mode, spp,
                                              seed, time, target_error, max_depth,
                                              surface_bounces)
    return _image(buffer, w, h), _json.loads(info)


def _hdr(a, what):
    a = _np.asarray(a)
    if a.ndim != 3 or a.shape[2] not in (3, 4) or a.shape[0] == 0 or a.shape[1] == 0:
        raise LightpropError(f"{what}: shape {a.shape}: give (H, W, 3) or (H, W, 4) linear radiance")
    return _np.ascontiguousarray(a, dtype=_np.float32)


def compare(test, reference, *, tonemap="aces", exposure=0.0):
    """RMSE and relMSE of the linear images, SSIM and FLIP of both tonemapped alike (as
    ``lightprop compare`` does for .exr files): a dict with ``rmse``, ``rel_mse``, ``ssim``
    and ``flip`` (0 for identical images). Alpha, if given, is ignored."""
    a, b = _hdr(test, "test"), _hdr(reference, "reference")
    if a.shape[:2] != b.shape[:2]:
        raise LightpropError(f"the images differ in size: {a.shape[1]}x{a.shape[0]} and "
                             f"{b.shape[1]}x{b.shape[0]}")
    if a.shape[2] != b.shape[2]:
        a, b = a[..., :3].copy(), b[..., :3].copy()
    h, w, c = a.shape
    return _json.loads(_lightprop.compare(a.tobytes(), b.tobytes(), w, h, c, tonemap,
                                          float(exposure)))


_IDENT = _re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


def _ron(value):
    """RON text of a sweep value: strings are RON as written (``"VoxelSpacing(1.0)"``)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float, _np.integer, _np.floating)):
        return repr(float(value)) if isinstance(value, (float, _np.floating)) else str(int(value))
    if isinstance(value, str):
        return value
    if isinstance(value, (list, tuple)):
        inner = ", ".join(_ron(v) for v in value)
        return f"[{inner}]" if isinstance(value, list) else f"({inner})"
    raise LightpropError(f"sweep value {value!r}: give a number, a bool, RON text or a list")


def _sweep_file(spec, out):
    """Writes a sweep given as a dict, with its scenes and pipelines, into ``<out>-inputs``
    beside the results folder."""
    out = _Path(out).resolve()
    inputs = out.parent / f"{out.name}-inputs"
    inputs.mkdir(parents=True, exist_ok=True)
    known = {"scenes", "pipelines", "grid", "size", "repeats", "seed", "unsupported",
             "tonemap", "exposure", "reference"}
    unknown = sorted(set(spec) - known)
    if unknown:
        raise LightpropError(f"sweep: unknown field(s) {', '.join(unknown)}; fields: "
                             f"{', '.join(sorted(known))}")
    embedded = dict(_lightprop.embedded_pipelines())
    scenes = []
    for i, s in enumerate(spec.get("scenes", [])):
        if isinstance(s, (str, _os.PathLike)):
            scenes.append(str(_Path(s).resolve()))
        else:
            s = _scene(s)
            path = inputs / f"scene-{i}.ron"
            _write_atomic(path, s.to_ron())
            scenes.append(str(path.resolve()))
    pipelines_ = []
    for p in spec.get("pipelines", []):
        p = _os.fspath(p)
        name = p if p.endswith(".ron") else f"{p}.ron"
        if name in embedded and not _Path(p).exists():
            path = inputs / name
            _write_atomic(path, embedded[name])
            pipelines_.append(str(path.resolve()))
        else:
            pipelines_.append(str(_Path(p).resolve()))
    fields = [
        "scenes: [" + ", ".join(_json.dumps(s) for s in scenes) + "]",
        "pipelines: [" + ", ".join(_json.dumps(p) for p in pipelines_) + "]",
    ]
    grid = spec.get("grid", {})
    if grid:
        fields.append("grid: {" + ", ".join(f"{_json.dumps(k)}: {_ron(list(v))}"
                                            for k, v in grid.items()) + "}")
    if "size" in spec:
        fields.append(f"size: {_ron(tuple(_size(spec['size'])))}")
    for key in ("repeats", "seed", "exposure"):
        if key in spec:
            fields.append(f"{key}: {_ron(spec[key])}")
    for key in ("unsupported", "tonemap"):
        if key in spec:
            if not _IDENT.match(str(spec[key])):
                raise LightpropError(f"sweep: {key} {spec[key]!r}: give a name, e.g. \"Skip\"")
            fields.append(f"{key}: {spec[key]}")
    ref = dict(spec.get("reference", {}))
    ref.setdefault("cache", str(inputs / "reference-cache"))
    parts = []
    for k, v in ref.items():
        if not _IDENT.match(str(k)):
            raise LightpropError(f"sweep: reference field {k!r}")
        parts.append(f"{k}: {_json.dumps(str(v)) if k == 'cache' else _ron(v)}")
    fields.append("reference: (" + ", ".join(parts) + ")")
    path = inputs / "sweep.ron"
    _write_atomic(path, "Sweep(\n    " + ",\n    ".join(fields) + ",\n)\n")
    return path


def sweep(spec, out=None, *, repeats=None, force=False, batch=8, adapter="auto"):
    """Runs an ablation sweep and returns its rows (dicts: ``scene``, ``pipeline``,
    ``parameters`` (a dict), ``method``, ``frame_ms``, ``slices``, ``rmse``, ``ssim``,
    ``flip``, ...; the path tracer's ladder rows have ``pipeline`` ``"reference"`` and
    ``parameters`` ``{"spp": ...}``).

    ``spec`` is a sweep file's path (docs/sweeps.md), or a dict of the same fields whose
    ``scenes`` may be :class:`Scene` objects and ``pipelines`` embedded names; grid values
    are numbers or RON text (``"VoxelSpacing(2.0)"``); the sweep file, scenes, pipelines and
    the reference cache it writes go to ``<out>-inputs``. Results go to ``out`` (for a file,
    default ``target/sweeps/<stem>``), resumed there unless ``force``."""
    if isinstance(spec, dict):
        if out is None:
            raise LightpropError("sweep: a sweep given as a dict needs out=FOLDER for its results")
        path = _sweep_file(spec, out)
    else:
        path = _Path(spec)
        if out is None:
            out = _Path("target/sweeps") / path.stem
    result = _json.loads(_lightprop.sweep(_os.fspath(path), _os.fspath(out), repeats, force,
                                          batch, adapter))
    rows = result["rows"]
    for r in rows:
        r["parameters"] = dict(r["parameters"])
    return rows
