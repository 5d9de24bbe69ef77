"""docs/python.md's example runs as written: every ```python block in order, in one
namespace, in a scratch folder; the ```python plot block too where matplotlib is
installed."""

import importlib.util
import math
import re
from pathlib import Path

DOC = Path(__file__).resolve().parents[2] / "docs" / "python.md"


def blocks():
    text = DOC.read_text(encoding="utf-8")
    return re.findall(r"^```(python(?: plot)?)\n(.*?)^```$", text, flags=re.S | re.M)


def test_the_example_runs(tmp_path, monkeypatch):
    found = blocks()
    assert len(found) >= 5, "docs/python.md lost its example"
    monkeypatch.chdir(tmp_path)
    namespace = {}
    plotted = False
    for info, code in found:
        if info == "python plot":
            if importlib.util.find_spec("matplotlib") is None:
                continue
            plotted = True
        exec(compile(code, f"{DOC}:{info}", "exec"), namespace)
    # What the example promises: an image, a turntable of distinct frames, and a sweep
    # whose coarsest spacing runs fewer slices than the finest.
    assert namespace["image"].shape == (64, 64, 3)
    frames = namespace["turntable"]
    assert len(frames) == 4
    assert any(float(abs(frames[0] - f).mean()) > 1e-4 for f in frames[1:])
    gpu = sorted(namespace["gpu"], key=lambda r: float(re.findall(r"[\d.]+", r["parameters"]["nodes.plan.spacing"])[0]))
    assert len(gpu) == 4 and gpu[0]["slices"] > gpu[-1]["slices"]
    assert all(math.isfinite(r["flip"]) for r in namespace["rows"])
    assert len(namespace["tracer"]) == 2
    if plotted:
        assert (tmp_path / "time_vs_flip.png").stat().st_size > 1000
