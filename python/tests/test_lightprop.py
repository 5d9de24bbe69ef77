"""The lightprop Python package against the renderer, the reference and the sweeps, on the
machine's adapter (lavapipe in CI). Sizes are small: the suite runs in well under a minute
there."""

import threading
import time

import numpy as np
import pytest

import lightprop as lp

CAMERA = {"Perspective": {"eye": [0.3, 0.4, 3.6], "target": [0.0, 0.0, 0.0], "fov_y_deg": 40.0}}
LIGHTS = [{"Directional": {"direction": [-0.4, -1.0, -0.3], "irradiance": [3.0, 3.0, 3.0]}}]
TRANSFER = {"extinction": [[0.0, 0.0], [1.0, 1.0]], "albedo": [[0.0, [0.8, 0.8, 0.8]]],
            "density_scale": 6.0}
BOUNDS = ((-1.0, -0.75, -0.5), (1.0, 0.75, 0.5))


def density():
    """A lopsided blob on a (z, y, x) = (8, 12, 16) grid: no axis symmetric, so a grid read
    with its axes swapped renders differently."""
    z, y, x = np.meshgrid(np.linspace(-1, 1, 8), np.linspace(-1, 1, 12), np.linspace(-1, 1, 16),
                          indexing="ij")
    d = np.exp(-((x - 0.3) ** 2 * 2.0 + (y + 0.2) ** 2 * 3.0 + z ** 2 * 1.5)) * (0.6 + 0.4 * x)
    return np.clip(d, 0.0, 1.0).astype(np.float32)


def array_scene():
    return lp.Scene.from_arrays(CAMERA, LIGHTS, density=density(), bounds=BOUNDS,
                                transfer=TRANSFER, background=[0.02, 0.02, 0.03])


def write_nrrd(path, d):
    nz, ny, nx = d.shape
    header = (f"NRRD0004\ntype: float\ndimension: 3\nsizes: {nx} {ny} {nz}\nencoding: raw\n"
              "endian: little\nspacings: 1 1 1\n\n")
    with open(path, "wb") as out:
        out.write(header.encode())
        out.write(np.ascontiguousarray(d, dtype="<f4").tobytes())


def ron_scene(nrrd):
    (a, b) = BOUNDS
    return f"""Scene(
    camera: Perspective(eye: (0.3, 0.4, 3.6), target: (0, 0, 0), fov_y_deg: 40.0),
    lights: [Directional(direction: (-0.4, -1.0, -0.3), irradiance: (3, 3, 3))],
    volumes: [Volume(
        bounds: (min: {a}, max: {b}),
        data: File(path: "{nrrd}", normalize: TypeRange),
        transfer: (extinction: [(0, 0), (1, 1)], albedo: [(0, (0.8, 0.8, 0.8))], density_scale: 6.0),
    )],
    background: (0.02, 0.02, 0.03),
)"""


def test_numpy_density_renders_as_the_same_grid_from_nrrd(tmp_path):
    d = density()
    write_nrrd(tmp_path / "blob.nrrd", d)
    from_file = lp.Scene.parse(ron_scene("blob.nrrd"), "blob.ron", tmp_path)
    a, report = lp.render(array_scene(), "volume_hard", size=48)
    b, _ = lp.render(from_file, "volume_hard", size=48)
    assert a.shape == (48, 48, 3) and a.dtype == np.float32
    assert a.mean() > 0.02, "the volume is lit and seen"
    # The same grid in the same box: the same texels, slices and shaders, so bit-identical.
    np.testing.assert_array_equal(a, b)
    # And the axis order matters: the grid with x and z swapped renders differently.
    swapped = lp.Scene.from_arrays(CAMERA, LIGHTS, density=np.ascontiguousarray(d.transpose(2, 1, 0)),
                                   bounds=BOUNDS, transfer=TRANSFER, background=[0.02, 0.02, 0.03])
    c, _ = lp.render(swapped, "volume_hard", size=48)
    assert np.abs(a - c).mean() > 1e-3
    assert report["slices"] > 0 and report["memory_bytes"] > 0
    nodes = [n["node"] for n in report["nodes"]]
    assert "eye" in nodes and "resolve" in nodes
    assert all(n["ms"] >= 0 for n in report["nodes"])


def cube():
    v = np.array([[x, y, z] for x in (-0.3, 0.3) for y in (-0.3, 0.3) for z in (-0.3, 0.3)])
    # Corner index = 4x + 2y + z; two counter-clockwise triangles per face, seen from outside.
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    f = np.array([t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))], dtype=np.int64)
    return v, f


def test_mesh_arrays_render_as_the_same_mesh_from_an_ascii_ply(tmp_path):
    v, f = cube()
    material = {"albedo": [0.7, 0.5, 0.3]}
    transform = {"translate": [0.0, -0.2, 0.6], "rotate_deg": [20.0, 30.0, 0.0]}
    arrays = array_scene().add_mesh(v, f, material=material, transform=transform)
    lines = ["ply", "format ascii 1.0", f"element vertex {len(v)}", "property float x",
             "property float y", "property float z", f"element face {len(f)}",
             "property list uchar int vertex_indices", "end_header"]
    lines += [" ".join(repr(float(c)) for c in p) for p in v.astype(np.float32)]
    lines += ["3 " + " ".join(str(i) for i in t) for t in f]
    (tmp_path / "cube.ply").write_text("\n".join(lines) + "\n")
    write_nrrd(tmp_path / "blob.nrrd", density())
    text = ron_scene("blob.nrrd").replace(
        "background:",
        'meshes: [(source: Ply("cube.ply"), material: (albedo: (0.7, 0.5, 0.3)), '
        "transform: (translate: (0, -0.2, 0.6), rotate_deg: (20, 30, 0)))],\n    background:")
    from_file = lp.Scene.parse(text, "cube.ron", tmp_path)
    a, report = lp.render(arrays, size=48)
    b, _ = lp.render(from_file, size=48)
    np.testing.assert_array_equal(a, b)
    plain, _ = lp.render(array_scene(), "mixed_hard", size=48)
    assert np.abs(a - plain).mean() > 1e-3, "the cube shows"
    assert report["pipeline"].startswith("mixed"), report["pipeline"]


def test_moving_the_camera_and_back_gives_the_first_image():
    r = lp.Renderer(array_scene(), "volume_hard", size=40)
    first, _ = r.render()
    eye = r.camera["Perspective"]["eye"]
    r.look_at([2.5, 1.0, 2.5])
    moved, _ = r.render()
    assert np.abs(first - moved).mean() > 1e-3
    r.look_at(eye)
    again, _ = r.render()
    np.testing.assert_array_equal(first, again)
    # The projection is compiled into the shaders: switching it is refused, clearly.
    with pytest.raises(lp.LightpropError, match="orthographic"):
        r.camera = {"Orthographic": {"eye": [0, 0, 4], "target": [0, 0, 0], "height": 2.0}}
    with pytest.raises(lp.LightpropError, match="fov_y_deg"):
        r.camera = {"Perspective": {"eye": [0, 0, 4], "target": [0, 0, 0], "fov_y_deg": 0.0}}


def test_bricked_volumes_render_as_the_dense_grid():
    dense, _ = lp.Renderer(array_scene(), "volume_hard", size=40).render()
    bricked, report = lp.Renderer(array_scene(), "volume_hard", size=40, volume_bricks=5).render()
    # The same voxels through a table and an atlas with a one-voxel apron: equal up to the
    # sampler's rounding (tests/integration/bricks.rs holds the same bound).
    assert dense.max() > 0.05
    assert np.abs(bricked - dense).max() <= 2e-3 * dense.max()
    with pytest.raises(lp.LightpropError, match="volume_bricks=1"):
        lp.Renderer(array_scene(), "volume_hard", size=40, volume_bricks=1)


def test_moving_the_light_changes_the_image_and_back_restores_it():
    r = lp.Renderer(array_scene(), "volume_hard", size=40)
    first, _ = r.render()
    r.lights = [{"Directional": {"direction": [1.0, -0.2, 0.0], "irradiance": [3.0, 3.0, 3.0]}}]
    moved, _ = r.render()
    assert np.abs(first - moved).mean() > 1e-3
    r.lights = LIGHTS
    again, _ = r.render()
    np.testing.assert_array_equal(first, again)
    with pytest.raises(lp.LightpropError, match="build a new Renderer"):
        r.lights = [{"Point": {"position": [0, 2, 0], "intensity": [1, 1, 1]}}]
    with pytest.raises(lp.LightpropError, match="lights"):
        r.lights = []


def test_a_transfer_edit_changes_the_image_and_back_restores_it():
    r = lp.Renderer(array_scene(), "volume_hard", size=40)
    first, _ = r.render()
    r.set_transfer(0, {"extinction": [[0.0, 0.0], [1.0, 3.0]], "albedo": [[0.0, [0.9, 0.5, 0.3]]],
                       "density_scale": 2.0})
    edited, _ = r.render()
    assert np.abs(first - edited).mean() > 1e-3
    assert r.scene.to_dict()["volumes"][0]["transfer"]["density_scale"] == 2.0
    with pytest.raises(lp.LightpropError, match=r"volumes\[0\]\.transfer"):
        r.set_transfer(0, {"extinction": [], "albedo": [[0.0, [0.9, 0.9, 0.9]]]})
    with pytest.raises(lp.LightpropError, match=r"volumes\[3\]"):
        r.set_transfer(3, {"extinction": [[0.0, 1.0]]})
    r.set_transfer(0, TRANSFER)
    again, _ = r.render()
    np.testing.assert_array_equal(first, again)


def test_switching_pipelines_gives_what_a_new_renderer_gives():
    r = lp.Renderer(array_scene(), "volume_hard", size=40)
    hard, _ = r.render()
    r.set_pipeline("volume_multiple")
    assert r.pipeline.startswith("volume"), r.pipeline
    multiple, report = r.render()
    fresh, _ = lp.Renderer(array_scene(), "volume_multiple", size=40).render()
    np.testing.assert_array_equal(multiple, fresh)
    assert report["scattering"] is not None
    r.set_pipeline("volume_hard")
    again, _ = r.render()
    np.testing.assert_array_equal(hard, again)
    with pytest.raises(lp.LightpropError, match="no embedded pipeline"):
        r.set_pipeline("no_such_pipeline")


def test_a_bad_scene_names_line_and_column(tmp_path):
    text = ("Scene(\n  camera: Perspective(eye: (0, 0, 5), target: (0, 0, 0), fov_y_deg: 30),\n"
            "  lights: [Directional(direction: (0, -1, 0), irradiance: (1, 1, 1))],\n"
            "  ambiant: (0, 0, 0),\n)")
    with pytest.raises(lp.LightpropError, match=r"^bad\.ron:4:\d+: .*ambiant"):
        lp.Scene.parse(text, "bad.ron")
    (tmp_path / "bad.ron").write_text(text)
    with pytest.raises(lp.LightpropError, match=r"bad\.ron:4:\d+:"):
        lp.Scene.load(tmp_path / "bad.ron")
    with pytest.raises(lp.LightpropError, match=r"^<dict>: field `lights\[0\].*`irradiance`$"):
        lp.Scene.from_dict({"camera": CAMERA, "lights": [{"Directional": {"direction": [0, -1, 0]}}]})
    with pytest.raises(lp.LightpropError, match="phase_g"):
        lp.Scene.from_dict({"camera": CAMERA, "lights": LIGHTS, "phase_g": 1.5})
    s = array_scene()
    with pytest.raises(lp.LightpropError, match="indices"):
        s.add_mesh(*cube()[:1], np.array([[0, 1, 99]]))
    with pytest.raises(lp.LightpropError, match="no file|cannot read"):
        lp.Renderer(lp.Scene.parse(ron_scene("missing.nrrd"), "m.ron", tmp_path), size=16)
    with pytest.raises(lp.LightpropError, match="PolygonPrepass"):
        lp.Renderer(s.add_mesh(*cube()), "volume_hard", size=16)
    with pytest.raises(lp.LightpropError, match="pipeline `nope`: .*volume_hard"):
        lp.Renderer(array_scene(), "nope", size=16)


def test_compare_of_an_image_with_itself_is_perfect():
    img, _ = lp.render(array_scene(), size=32)
    same = lp.compare(img, img)
    assert (same["flip"], same["rmse"], same["rel_mse"]) == (0.0, 0.0, 0.0)
    assert same["ssim"] == pytest.approx(1.0, abs=1e-12)  # a mean of windows' ratios
    brighter = lp.compare(img * 1.5, img)
    assert brighter["flip"] > 0.01 and brighter["rmse"] > 0.0 and brighter["ssim"] < 1.0
    with pytest.raises(lp.LightpropError, match="differ in size"):
        lp.compare(img, img[:16])


def test_reference_agrees_with_the_renderer():
    scene = array_scene()
    truth, info = lp.reference(scene, size=24, spp=32, seed=1)
    assert truth.shape == (24, 24, 3) and np.all(np.isfinite(truth)) and truth.min() >= 0
    assert info["spp"] == 32 and info["mode"] == "single"
    gpu, _ = lp.render(scene, size=24)
    # The same optical model: the renderer lands near the path tracer (the planner's sweeps
    # see FLIP under 0.1 at this spacing); a different scene would not.
    assert lp.compare(gpu, truth)["flip"] < 0.08  # 0.037 measured on lavapipe
    other = lp.Scene.from_arrays(CAMERA, LIGHTS, density=density() * 0.2, bounds=BOUNDS,
                                 transfer=TRANSFER, background=[0.02, 0.02, 0.03])
    dim, _ = lp.render(other, size=24)
    assert lp.compare(dim, truth)["flip"] > 2 * lp.compare(gpu, truth)["flip"]  # 0.146


def test_reference_bounds_surface_bounces():
    # A floor under the medium: with surfaces lit directly only, less light reaches the eye
    # than with full transport, and more than with single scattering.
    scene = lp.Scene.from_dict({
        "camera": {"Perspective": {"eye": [0.0, 1.5, 3.0], "target": [0.0, 0.3, 0.0],
                                   "fov_y_deg": 40.0}},
        "lights": [{"Directional": {"direction": [0.3, -1.0, -0.2], "irradiance": [3.0, 3.0, 3.0]}}],
        "volumes": [{"bounds": {"min": [-0.6, 0.2, -0.6], "max": [0.6, 0.8, 0.6]},
                     "data": {"Procedural": {"kind": {"Box": {"min": [0.0, 0.0, 0.0],
                                                              "max": [1.0, 1.0, 1.0]}},
                                             "resolution": [8, 8, 8]}},
                     "transfer": {"extinction": [[0.0, 0.0], [1.0, 1.0]],
                                  "albedo": [[0.0, [0.95, 0.95, 0.95]]],
                                  "density_scale": 3.0}}],
        "meshes": [{"source": {"Plane": {"size": [4.0, 4.0]}},
                    "material": {"albedo": [0.9, 0.9, 0.9]}}],
    })
    mean = lambda img: float(img.mean())
    single, _ = lp.reference(scene, size=24, spp=64, seed=1)
    direct, _ = lp.reference(scene, size=24, mode="multiple", spp=64, seed=1, surface_bounces=0)
    full, _ = lp.reference(scene, size=24, mode="multiple", spp=64, seed=1)
    assert mean(single) < mean(direct) < mean(full)
    with pytest.raises(lp.LightpropError, match="surface_bounces"):
        lp.reference(scene, size=8, spp=1, surface_bounces=0)


def test_sweep_returns_rows(tmp_path):
    rows = lp.sweep({
        "scenes": [array_scene()],
        "pipelines": ["volume_hard"],
        "grid": {"nodes.plan.spacing": ["VoxelSpacing(1.0)", "VoxelSpacing(4.0)"]},
        "size": 24,
        "repeats": 1,
        "reference": {"truth_spp": 16, "ladder": [2]},
    }, out=tmp_path / "sweep")
    gpu = [r for r in rows if r["pipeline"] != "reference"]
    assert len(gpu) == 2 and len(rows) == 3, [r["method"] for r in rows]
    assert [r["parameters"] for r in rows if r["pipeline"] == "reference"] == [{"spp": "2"}]
    spacings = sorted(r["parameters"]["nodes.plan.spacing"] for r in gpu)
    assert spacings == ["VoxelSpacing(1.0)", "VoxelSpacing(4.0)"]
    fine, coarse = sorted(gpu, key=lambda r: r["parameters"]["nodes.plan.spacing"])
    assert fine["slices"] > coarse["slices"]
    assert all(r["frame_ms"] > 0 and 0 <= r["flip"] <= 1 for r in rows)
    assert (tmp_path / "sweep" / "results.csv").exists()
    assert (tmp_path / "sweep-inputs" / "sweep.ron").exists()


def test_the_gil_is_released_while_rendering():
    r = lp.Renderer(array_scene(), "volume_hard", size=128)
    r.render()
    window = {}

    def work():
        # One call: Python cannot switch threads inside it unless the call lets go of the GIL.
        window["start"] = time.perf_counter()
        r.render()
        window["end"] = time.perf_counter()

    t = threading.Thread(target=work)
    ticks = []
    t.start()
    while t.is_alive():
        ticks.append(time.perf_counter())
    t.join()
    lo, hi = window["start"], window["end"]
    span = hi - lo
    inside = [x for x in ticks if lo + 0.1 * span < x < hi - 0.1 * span]
    # Holding the GIL through the render would leave this thread no tick inside the window.
    assert len(inside) > 100, (len(inside), span)


def test_pipelines_lists_the_embedded_ones():
    names = lp.pipelines()
    assert "volume_hard.ron" in names and "mixed_soft.ron" in names


def test_a_scene_round_trips_through_ron_and_dict(tmp_path):
    s = array_scene().add_mesh(*cube())
    again = lp.Scene.parse(s.to_ron(), "again.ron")
    assert again.to_dict() == s.to_dict()
    assert lp.Scene.from_dict(s.to_dict()).to_dict() == s.to_dict()
    path = s.save(tmp_path / "scene.ron")
    assert lp.Scene.load(path).to_dict() == s.to_dict()
    with pytest.raises(lp.LightpropError, match="exists"):
        s.save(path)
    s.phase_g = 0.4
    assert s.phase_g == pytest.approx(0.4)
    with pytest.raises(lp.LightpropError, match="phase_g"):
        s.phase_g = 2.0
    assert s.phase_g == pytest.approx(0.4), "a rejected value leaves the scene as it was"
