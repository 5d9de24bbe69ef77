#!/usr/bin/env python3
"""Cross-check lightprop's reference path tracer against Mitsuba 3 on drawn scenes.

For each scene (by default the generalization suite's draw: `lightprop accuracy
--write-scenes`, oblique cameras, tilted and area lights, clouds, slabs and meshes), it
  1. exports it with `lightprop export mitsuba` (full transport, volpath max_depth -1),
  2. renders it with Mitsuba at --spp twice (seeds 1 and 2: Mitsuba's own noise),
  3. renders `lightprop reference --mode multiple` at --spp (full transport),
  4. compares the reference with Mitsuba's first image, and Mitsuba's second with its first:
     the ratio of mean luminance, the mean relative difference of 8x8-pixel block means, and
     FLIP (`lightprop compare`, aces).
A scene agrees when the reference's differences stay within twice Mitsuba's own, plus 1%
for the means. Writes OUT/crosscheck.csv and OUT/crosscheck.md (a table with the machine,
versions and settings). Run it through benches/peers/crosscheck.sh, which provides the venv.
"""
import argparse
import csv
import os
import platform
import subprocess
import sys
import time

LUMA = (0.2126, 0.7152, 0.0722)
# Between the export's notes in crosscheck.csv (a note may hold "; ").
SEP = " || "


def run(cmd, what):
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"error: {what} failed ({' '.join(cmd)}):\n{r.stderr.strip()}")
    return r.stdout


def luminance(path, mi, np):
    img = np.array(mi.Bitmap(path), dtype=np.float64)
    if img.ndim != 3 or img.shape[2] < 3:
        sys.exit(f"error: {path}: expected an RGB image, got shape {img.shape}")
    return img[..., 0] * LUMA[0] + img[..., 1] * LUMA[1] + img[..., 2] * LUMA[2]


def block_error(a, b, np, block=8):
    """Mean |a - b| / mean(b) over block x block means (noise-averaged, spatially resolved)."""
    h, w = (a.shape[0] // block) * block, (a.shape[1] // block) * block
    if h == 0 or w == 0:
        return float("nan")

    def means(x):
        return x[:h, :w].reshape(h // block, block, w // block, block).mean(axis=(1, 3))

    ma, mb = means(a), means(b)
    return float(np.abs(ma - mb).mean() / max(mb.mean(), 1e-12))


def flip(bin_, test, ref):
    out = run([bin_, "compare", test, ref], f"lightprop compare {test} {ref}")
    for line in out.splitlines():
        if line.startswith("FLIP:"):
            return float(line.split()[1])
    sys.exit(f"error: lightprop compare printed no FLIP line:\n{out}")


def write_markdown(path, rows, header):
    """The table of `rows` (as crosscheck.csv holds them) under `header`; returns how many
    scenes agree. Notes that differ only in their numbers (a background colour) count once."""
    import re

    truthy = lambda v: v is True or v == "True"
    agree = sum(truthy(r["agrees"]) for r in rows)
    with open(path, "w") as f:
        f.write("# lightprop reference against Mitsuba 3\n\n")
        f.write(header + "\n\n")
        f.write(
            "| scene | mean ratio (Mitsuba seed 2 / 1) | 8x8 block error (noise) | FLIP (noise) "
            "| export notes | agrees |\n|---|---|---|---|---|---|\n"
        )
        for r in rows:
            notes = r["approximations"]
            f.write(
                f"| {r['scene']} | {float(r['ratio']):.4f} ({float(r['ratio_noise']):.4f}) | "
                f"{float(r['block']):.4f} ({float(r['block_noise']):.4f}) | "
                f"{float(r['flip']):.4f} ({float(r['flip_noise']):.4f}) | "
                f"{len(notes.split(SEP)) if notes else 0} | "
                f"{'yes' if truthy(r['agrees']) else '**no**'} |\n"
            )
        f.write(f"\n{agree} of {len(rows)} scenes agree.\n")
        notes = {}
        for r in rows:
            for x in r["approximations"].split(SEP):
                if x:
                    stem = re.sub(r"\([-0-9.e, ]+\)|\[[0-9, ]+\]", "(...)", x)
                    notes.setdefault(stem, stem)
        if notes:
            f.write("\nWhat the exports note they could not express or compute the same way:\n\n")
            for x in sorted(notes):
                f.write(f"- {x}\n")
    return agree


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("-o", "--output", required=True, help="output folder")
    p.add_argument("--lightprop", required=True, help="the lightprop binary")
    p.add_argument("--size", default="64x64", help="WxH (default 64x64)")
    p.add_argument("--spp", type=int, default=1024, help="samples per pixel of every image")
    p.add_argument("--seed", type=int, default=1, help="the accuracy draw's seed")
    p.add_argument("--count", type=int, default=48, help="scenes to draw")
    p.add_argument("--variant", default="scalar_rgb")
    p.add_argument("--force", action="store_true", help="replace an earlier run's files")
    p.add_argument(
        "--report",
        metavar="HEADER",
        help="only write OUT/crosscheck.md again from OUT/crosscheck.csv, under HEADER",
    )
    p.add_argument("scenes", nargs="*", help=".ron scenes (default: the accuracy draw)")
    a = p.parse_args()
    if a.spp < 1 or a.count < 1:
        sys.exit("error: --spp and --count must be at least 1")
    try:
        w, h = (int(v) for v in a.size.lower().split("x"))
    except ValueError:
        sys.exit(f"error: --size {a.size}: expected WxH, e.g. 64x64")
    out = a.output
    table = os.path.join(out, "crosscheck.csv")
    if a.report is not None:
        with open(table) as f:
            rows = list(csv.DictReader(f))
        agree = write_markdown(os.path.join(out, "crosscheck.md"), rows, a.report)
        print(f"{agree} of {len(rows)} scenes agree")
        return
    if os.path.exists(table) and not a.force:
        sys.exit(f"error: {table} exists; pass --force to run again")
    os.makedirs(out, exist_ok=True)

    import mitsuba as mi
    import numpy as np

    mi.set_variant(a.variant)
    here = os.path.dirname(os.path.abspath(__file__))
    render_py = os.path.join(here, "mitsuba_render.py")

    scenes = a.scenes
    if not scenes:
        drawn = os.path.join(out, "scenes")
        os.makedirs(drawn, exist_ok=True)
        run(
            [a.lightprop, "accuracy", "--seed", str(a.seed), "--count", str(a.count),
             "--write-scenes", drawn],
            "lightprop accuracy --write-scenes",
        )
        scenes = sorted(os.path.join(drawn, f) for f in os.listdir(drawn) if f.endswith(".ron"))
        if not scenes:
            sys.exit(f"error: lightprop accuracy wrote no scene into {drawn}")

    rows = []
    t_all = time.time()
    for scene in scenes:
        name = os.path.splitext(os.path.basename(scene))[0]
        d = os.path.join(out, name)
        os.makedirs(d, exist_ok=True)
        export = os.path.join(d, "export")
        readme = run(
            [a.lightprop, "export", "mitsuba", scene, "-o", export, "--size", a.size,
             "--spp", str(a.spp), "--force"],
            f"lightprop export mitsuba {scene}",
        )
        # What the export could not express or computes differently (its README.txt).
        approx, section = [], None
        for line in readme.splitlines():
            if line.startswith("Not expressible") or line.startswith("Expressed, but"):
                section = line
            elif section and line.startswith("  - "):
                approx.append(line[4:].strip())
            elif line and not line.startswith(" "):
                section = None
        images = {}
        seconds = {}
        for seed in (1, 2):
            img = os.path.join(d, f"mitsuba_{seed}.exr")
            t0 = time.time()
            run(
                [sys.executable, render_py, export, "--spp", str(a.spp), "--seed", str(seed),
                 "--variant", a.variant, "-o", img],
                f"Mitsuba on {export}",
            )
            seconds[f"mitsuba_{seed}"] = time.time() - t0
            images[f"mitsuba_{seed}"] = img
        ref = os.path.join(d, "reference.exr")
        t0 = time.time()
        run(
            [a.lightprop, "reference", scene, "--mode", "multiple", "--spp", str(a.spp),
             "--seed", "1", "--size", a.size, "-o", ref, "--force"],
            f"lightprop reference {scene}",
        )
        seconds["reference"] = time.time() - t0
        m1 = luminance(images["mitsuba_1"], mi, np)
        m2 = luminance(images["mitsuba_2"], mi, np)
        r = luminance(ref, mi, np)
        if m1.shape != r.shape:
            sys.exit(f"error: {name}: Mitsuba's image is {m1.shape}, the reference's {r.shape}")
        mean_m1 = float(m1.mean())
        row = {
            "scene": name,
            "ratio": float(r.mean()) / max(mean_m1, 1e-12),
            "ratio_noise": float(m2.mean()) / max(mean_m1, 1e-12),
            "block": block_error(r, m1, np),
            "block_noise": block_error(m2, m1, np),
            "flip": flip(a.lightprop, ref, images["mitsuba_1"]),
            "flip_noise": flip(a.lightprop, images["mitsuba_2"], images["mitsuba_1"]),
            "mitsuba_s": seconds["mitsuba_1"],
            "reference_s": seconds["reference"],
            "approximations": SEP.join(approx),
        }
        noise = abs(row["ratio_noise"] - 1.0)
        row["agrees"] = (
            abs(row["ratio"] - 1.0) <= 2.0 * noise + 0.01
            and row["block"] <= 2.0 * row["block_noise"] + 0.01
            and row["flip"] <= 2.0 * row["flip_noise"] + 0.005
        )
        rows.append(row)
        print(
            f"{name}: mean ratio {row['ratio']:.4f} (Mitsuba's noise {row['ratio_noise']:.4f}), "
            f"block error {row['block']:.4f} ({row['block_noise']:.4f}), FLIP {row['flip']:.4f} "
            f"({row['flip_noise']:.4f}) -> {'agrees' if row['agrees'] else 'DIFFERS'}",
            flush=True,
        )

    fields = list(rows[0].keys())
    with open(table, "w", newline="") as f:
        wr = csv.DictWriter(f, fieldnames=fields)
        wr.writeheader()
        for row in rows:
            wr.writerow(row)
    header = (
        f"Mitsuba {mi.__version__} ({a.variant}); {w}x{h}, {a.spp} spp each; full transport "
        f"(reference --mode multiple, volpath max_depth -1). Draw seed {a.seed}. "
        f"{os.cpu_count()} cores, {platform.processor() or platform.machine()}; "
        f"{time.time() - t_all:.0f} s in all."
    )
    agree = write_markdown(os.path.join(out, "crosscheck.md"), rows, header)
    print(f"{agree} of {len(rows)} scenes agree; {table}")
    sys.exit(0 if agree == len(rows) else 1)


if __name__ == "__main__":
    main()
