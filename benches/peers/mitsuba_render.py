#!/usr/bin/env python3
"""Render a scene folder written by `lightprop export mitsuba` with Mitsuba 3 and write the
linear HDR image that lightprop's renderers would show.

The export hides directly seen emitters and keeps the background radiance in
background.txt (Mitsuba has one environment, lightprop shows `background` to camera rays
and lights with `ambient`). The film has an alpha channel that is 1 where the camera path
scattered in the medium or hit a non-null surface, so this script writes
rgb + (1 - alpha) * background.

Prints one line: `load_seconds S render_seconds S`.
"""
import argparse
import os
import sys
import time


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("scene_dir", help="folder written by `lightprop export mitsuba`")
    p.add_argument("--spp", type=int, required=True, help="samples per pixel")
    p.add_argument("--size", help="WxH (default: the export's --size)")
    p.add_argument("--max-depth", type=int, help="volpath max_depth (default: the export's)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--variant", default="scalar_rgb")
    p.add_argument("-o", "--output", required=True, help="output .exr")
    a = p.parse_args()
    if a.spp < 1:
        sys.exit("error: --spp must be at least 1")
    xml = os.path.join(a.scene_dir, "scene.xml")
    bg_path = os.path.join(a.scene_dir, "background.txt")
    for f in (xml, bg_path):
        if not os.path.isfile(f):
            sys.exit(f"error: {f}: missing; is {a.scene_dir} a `lightprop export mitsuba` folder?")
    with open(bg_path) as f:
        try:
            bg = [float(x) for x in f.read().split()]
        except ValueError:
            bg = []
    if len(bg) != 3:
        sys.exit(f"error: {bg_path}: expected three numbers `r g b`")

    import mitsuba as mi
    import numpy as np

    mi.set_variant(a.variant)
    params = {"spp": str(a.spp)}
    if a.size:
        try:
            w, h = (int(v) for v in a.size.lower().split("x"))
        except ValueError:
            sys.exit(f"error: --size {a.size}: expected WxH, e.g. 256x256")
        params.update(resx=str(w), resy=str(h))
    if a.max_depth is not None:
        params["max_depth"] = str(a.max_depth)
    t0 = time.perf_counter()
    scene = mi.load_file(xml, **params)
    t1 = time.perf_counter()
    img = np.array(mi.render(scene, spp=a.spp, seed=a.seed))
    t2 = time.perf_counter()
    if img.ndim != 3 or img.shape[2] != 4:
        sys.exit(f"error: expected an RGBA film, got an image of shape {img.shape}")
    rgb = img[..., :3] + (1.0 - img[..., 3:4]) * np.asarray(bg, dtype=np.float32)
    mi.Bitmap(np.ascontiguousarray(rgb, dtype=np.float32)).write(a.output)
    print(f"load_seconds {t1 - t0:.3f} render_seconds {t2 - t1:.3f}")


if __name__ == "__main__":
    main()
