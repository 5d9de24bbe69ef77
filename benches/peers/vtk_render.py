"""VTK as a peer (benches/peers/vtk.sh): times VTK's GPU volume ray caster with volumetric
scattering (shadow rays through the volume: self-shadowing, no multiple scattering) on the
sigma_t grid `lightprop export mitsuba` writes (.vol), offscreen through EGL: the first frame
and the median of N warm frames, then the last frame as a PNG.

Usage: vtk_render.py SIGMA_T.vol SIZE FRAMES OUT.png

The camera, light direction and albedo are benches/peers/vtk_cloud.ron's. Sampling matches
lightprop's default: one sample per voxel along the ray (VTK's sample distance) against
lightprop's slices one voxel apart. Opacity maps sigma_t linearly (unit distance 1 / max),
which is Beer-Lambert per sample."""
import os, struct, sys, time
os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
import numpy as np
import vtk
from vtk.util import numpy_support

if len(sys.argv) != 5:
    raise SystemExit(__doc__)
path, size, frames, out = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
raw = open(path, "rb").read()
assert raw[:3] == b"VOL" and raw[3] == 3
enc, nx, ny, nz, ch = struct.unpack("<5i", raw[4:24])
bbox = struct.unpack("<6f", raw[24:48])
sigma = np.frombuffer(raw[48:], np.float32).reshape(nz, ny, nx, ch)[..., 0]
img = vtk.vtkImageData()
img.SetDimensions(nx, ny, nz)
img.SetSpacing((bbox[3]-bbox[0])/nx, (bbox[4]-bbox[1])/ny, (bbox[5]-bbox[2])/nz)
img.SetOrigin(bbox[0], bbox[1], bbox[2])
img.GetPointData().SetScalars(numpy_support.numpy_to_vtk(sigma.ravel(), deep=True))
top = float(sigma.max())
mapper = vtk.vtkGPUVolumeRayCastMapper()
mapper.SetInputData(img)
mapper.SetVolumetricScatteringBlending(1.0)  # volumetric shadows, no surface shading
mapper.SetGlobalIlluminationReach(1.0)
mapper.AutoAdjustSampleDistancesOff()
mapper.SetSampleDistance((bbox[3]-bbox[0]) / nx)
prop = vtk.vtkVolumeProperty()
prop.ShadeOn()
prop.SetInterpolationTypeToLinear()
color = vtk.vtkColorTransferFunction(); color.AddRGBPoint(0, 0.9, 0.9, 0.9); color.AddRGBPoint(top, 0.9, 0.9, 0.9)
opacity = vtk.vtkPiecewiseFunction(); opacity.AddPoint(0, 0.0); opacity.AddPoint(top, 1.0)
prop.SetColor(color); prop.SetScalarOpacity(opacity)
# Opacity 1 at the largest sigma_t over one unit of length (VTK's unit distance).
prop.SetScalarOpacityUnitDistance(1.0 / max(top, 1e-6))
prop.SetScatteringAnisotropy(0.0)
volume = vtk.vtkVolume(); volume.SetMapper(mapper); volume.SetProperty(prop)
ren = vtk.vtkRenderer(); ren.AddVolume(volume); ren.SetBackground(0.1, 0.12, 0.15)
ren.RemoveAllLights()
light = vtk.vtkLight(); light.SetLightTypeToSceneLight(); light.SetPositional(False)
light.SetPosition(0.45, 1.0, 0.35); light.SetFocalPoint(0, 0, 0); light.SetIntensity(1.0)
ren.AddLight(light)
cam = ren.GetActiveCamera(); cam.SetPosition(0.2, 0.9, 3.4); cam.SetFocalPoint(0, 0, 0); cam.SetViewUp(0, 1, 0); cam.SetViewAngle(38.0)
win = vtk.vtkRenderWindow(); win.SetOffScreenRendering(1); win.AddRenderer(ren); win.SetSize(size, size)
times = []
for i in range(frames + 1):
    t = time.perf_counter(); win.Render(); times.append(time.perf_counter() - t)
caps = win.ReportCapabilities().splitlines()
print("; ".join(l.strip() for l in caps if "renderer string" in l or "version string" in l))
print(f"first {times[0]*1000:.1f} ms, warm median {np.median(times[1:])*1000:.1f} ms over {frames}")
w2i = vtk.vtkWindowToImageFilter(); w2i.SetInput(win); w2i.Update()
png = vtk.vtkPNGWriter(); png.SetFileName(out); png.SetInputConnection(w2i.GetOutputPort()); png.Write()
