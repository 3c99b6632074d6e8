"""The course's benchmarks: ``make bench`` runs this file and writes benchmarks/results.json as
``{name: {"value": number, "unit": "...", "target": "..."}}`` and a table; the machine the figures
come from is written to benchmarks/machine.json. Benchmarks are measurements, not tests: nothing
here fails on a slow machine. Each timing is the median of several runs, after one warm-up run.

Usage: python benchmarks/run.py [--quick] [NAME ...]   (--quick skips executing the course)
"""
from __future__ import annotations

import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
BENCHES = {}


def bench(name, unit, target=""):
    def deco(fn):
        BENCHES[name] = (fn, unit, target)
        return fn
    return deco


def median_time(fn, repeat=5, warmup=1):
    for _ in range(warmup):
        fn()
    ts = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return statistics.median(ts)


# ---- widgets ------------------------------------------------------------------------------------
@bench("loopshaper_update_ms", "ms", "<= 30")
def loopshaper_update_ms():
    """One LoopShaper update on the running example with all its bounds: the kernel-side work of a
    slider drag (new K, loop, bound checks, U-contour and dense margin check, artists' data and the
    readout), without the figure's rendering (see loopshaper_redraw_ms)."""
    import matplotlib
    matplotlib.use("Agg")
    from qftedu.widgets import LoopShaper

    ls = LoopShaper()
    ls._redraw = lambda: None
    return 1e3 * median_time(ls.update, repeat=21)


@bench("loopshaper_redraw_ms", "ms")
def loopshaper_redraw_ms():
    """A full Agg render of the LoopShaper's figure (a whole draw: when limits, titles or the set of
    artists change; a drag's frames are blitted, see loopshaper_frame_ms)."""
    import matplotlib
    matplotlib.use("Agg")
    from qftedu.widgets import LoopShaper

    ls = LoopShaper()
    return 1e3 * median_time(ls.fig.canvas.draw, repeat=11)


@bench("loopshaper_frame_ms", "ms")
def loopshaper_frame_ms():
    """One frame of a LoopShaper drag as the kernel makes it for a browser's view: the update, the
    changing artists drawn over the cached background, the unchanging text laid over, the changed
    pixels encoded as a PNG frame (not sent: no browser here)."""
    import matplotlib
    matplotlib.use("Agg")
    from qftedu.widgets import LoopShaper

    ls = LoopShaper()
    ls.view.show_frame = lambda *frame: None
    ls.view._message(None, {"type": "ready", "ratio": 1.0}, [])
    k = ls.sliders[0][0]
    values = iter(k.value * (1 + 0.002 * np.sin(np.arange(1000))))
    return 1e3 * median_time(lambda: setattr(k, "value", float(next(values))), repeat=21)


_MEASURED = {}


def _measured_once(module: str) -> dict:
    """The figures of benchmarks/<module>.py (its ``measure()``), measured once for every benchmark
    that reads them; its ``table()`` is printed and the figures written to benchmarks/<module>.json."""
    if module not in _MEASURED:
        import importlib

        m = importlib.import_module(module)
        _MEASURED[module] = m.measure()
        print(m.table(_MEASURED[module]), flush=True)
        (ROOT / "benchmarks" / f"{module}.json").write_text(json.dumps(_MEASURED[module], indent=2) + "\n")
    return _MEASURED[module]


def _widget_speed() -> dict:
    """Every widget's drag latency and redraw rate in Chromium (benchmarks/widget_latency.py)."""
    return _measured_once("widget_latency")


@bench("widget_drag_ms", "ms", "<= 100 (median of 20 drags; the slowest widget)")
def widget_drag_ms():
    """From a pointer event on a slider handle to the changed frame of the figure, in Chromium
    under Voila: the median of 20 small drags, for the slowest of the course's widgets."""
    return max(r["drag_ms"] for r in _widget_speed().values())


@bench("widget_redraws_per_s", "1/s", ">= 20 (continuous drag; the slowest widget)")
def widget_redraws_per_s():
    """Frames a second a figure shows during a continuous 3-second drag, for the slowest widget whose
    slider updates during a drag (every course widget's does; the LP shaper's frames during a drag
    show the requested window, its LP solved when the drag rests)."""
    return min(r["redraws_per_s"] for r in _widget_speed().values() if r.get("continuous", True))


def _grading_speed() -> dict:
    """The grader's speed (benchmarks/grading_speed.py)."""
    return _measured_once("grading_speed")


@bench("grading_s_per_submission", "s", "<= 3 x grading_floor_s")
def grading_s_per_submission():
    """Grading a correct submission of exercise 06 with --jobs 1 (a worker already started), in the sandbox."""
    return _grading_speed()["per_submission_s"]


@bench("grading_floor_s", "s")
def grading_floor_s():
    """The floor, measured in the same run: a fresh Jupyter kernel started and `import qftedu` run in it."""
    return _grading_speed()["floor_s"]


@bench("grading_vs_floor", "ratio", "<= 3")
def grading_vs_floor():
    """grading_s_per_submission / grading_floor_s."""
    return _grading_speed()["ratio"]


@bench("grading_class_200_jobs2_min", "min")
def grading_class_200_jobs2_min():
    """A class of 200 correct submissions of exercise 06 with --jobs 2, from a run of 12 (start + rate)."""
    return _grading_speed()["class_200_jobs2_min"]


# ---- the core -----------------------------------------------------------------------------------
@bench("bounds_vs_numpy_pass", "ratio", "<= 10")
def bounds_vs_numpy_pass():
    """Margin and sensitivity bounds for a 5,000-point template at 8 frequencies on the 1° phase
    grid, then `satisfied` for the whole Nichols raster (361 phases × 200 magnitudes) at every
    frequency; divided by one plain numpy pass evaluating |L/(1+L)| for every template point at
    every grid phase (at the loop gain 0 dB): the floor any exact method pays."""
    from qftedu import bounds
    from qftedu.cases import horowitz

    w = horowitz.frequencies
    tpl = horowitz.plant.template(w, "random", n=5000)
    phases = bounds.PHASES
    mags = np.linspace(-60, 60, 200)
    raster = (10 ** (mags[None, :] / 20) * np.exp(1j * np.radians(phases[:, None]))).ravel()

    def ours():
        b = bounds.combine(bounds.margin(tpl, 1.2), bounds.sensitivity(tpl, 2.0))
        b.satisfied(np.tile(raster, (w.size, 1)))

    rel = tpl.points / tpl.points[:, :1]
    e = np.exp(1j * np.radians(phases))

    def numpy_pass():
        L = e[None, :, None] * rel[:, None, :]
        np.abs(L / (1 + L))

    return median_time(ours, repeat=3) / median_time(numpy_pass, repeat=3)


def _disturbance_case(n):
    """The Horowitz plant's template of n random plants at its 8 frequencies, with the weights of
    the disturbance benchmarks: input disturbance |P/(1+L)| ≤ 0.1 (−20 dB), control effort
    |K/(1+L)| ≤ 10 (+20 dB)."""
    from qftedu.cases import horowitz

    return horowitz.plant.template(horowitz.frequencies, "random", n=n), {"input_disturbance": 0.1, "control_effort": 10.0}


def _disturbance_vs_numpy_pass(name):
    """The bound ``name`` (input_disturbance or control_effort) for a 4,000-point template at 8
    frequencies on the 1° phase grid, divided by one plain numpy pass evaluating that closed-loop
    quantity for every template point at every grid phase (at the loop gain 0 dB): the floor any
    exact method on the full template pays."""
    from qftedu import bounds

    tpl, weights = _disturbance_case(4000)
    fn = getattr(bounds, name)
    rel = tpl.points / tpl.points[:, :1]
    e = np.exp(1j * np.radians(bounds.PHASES))

    def numpy_pass():
        L = e[None, :, None] * rel[:, None, :]
        if name == "input_disturbance":
            np.abs(tpl.points[:, None, :] / (1 + L))
        else:
            np.abs(e[None, :, None] / tpl.points[:, None, :1] / (1 + L))

    return median_time(lambda: fn(tpl, weights[name]), repeat=3) / median_time(numpy_pass, repeat=3)


@bench("input_disturbance_vs_numpy_pass", "ratio", "<= 10")
def input_disturbance_vs_numpy_pass():
    """Input-disturbance bound |P/(1+L)| ≤ 0.1, 4,000 plants × 8 frequencies, over one numpy pass
    of |P/(1+L)| (see :func:`_disturbance_vs_numpy_pass`)."""
    return _disturbance_vs_numpy_pass("input_disturbance")


@bench("control_effort_vs_numpy_pass", "ratio", "<= 10")
def control_effort_vs_numpy_pass():
    """Control-effort bound |K/(1+L)| ≤ 10, 4,000 plants × 8 frequencies, over one numpy pass of
    |K/(1+L)| (see :func:`_disturbance_vs_numpy_pass`)."""
    return _disturbance_vs_numpy_pass("control_effort")


@bench("disturbance_bounds_4000_vs_40", "ratio", "")
def disturbance_bounds_4000_vs_40():
    """Both disturbance bounds (input disturbance and control effort) for 4,000 plants, divided by
    the same for 40 plants (8 frequencies, 1° phase grid): how the cost grows with the template."""
    from qftedu import bounds

    def both(case):
        tpl, weights = case
        return lambda: [getattr(bounds, k)(tpl, v) for k, v in weights.items()]

    return median_time(both(_disturbance_case(4000)), repeat=3) / median_time(both(_disturbance_case(40)), repeat=5)


@bench("input_disturbance_4000_s", "s", "< 1.56 (Terasoft toolbox, Octave)")
def input_disturbance_4000_s():
    """The input-disturbance bound alone, 4,000 plants × 8 frequencies, 1° phase grid (seconds)."""
    from qftedu import bounds

    tpl, weights = _disturbance_case(4000)
    return median_time(lambda: bounds.input_disturbance(tpl, weights["input_disturbance"]), repeat=3)


@bench("tracking_40_vs_41_points", "ratio", "~1")
def tracking_40_vs_41_points():
    """Tracking bounds of the Horowitz plant at 5 frequencies for a template of 40 plants divided
    by the same for 41 (one path for every size: no cliff between them)."""
    from qftedu import bounds
    from qftedu.cases import horowitz

    w = np.array([0.5, 1.0, 2.0, 5.0, 10.0])

    def run(n):
        tpl = horowitz.plant.template(w, "random", n=n - 1)
        return lambda: bounds.tracking(tpl, horowitz.tracking_upper, horowitz.tracking_lower)

    return median_time(run(40), repeat=5) / median_time(run(41), repeat=5)


@bench("lp_solve_200_s", "s", "< 1")
def lp_solve_200_s():
    """One LP of the Bryant–Halikias design: 200 log-gain variables, 74 bound frequencies."""
    from qftedu.cases import bryant_halikias as bh
    from qftedu.shaping import LPModel, lp

    pr = bh.problem
    B = lp.with_u_contour(pr.bounds, pr.u_contour)
    model = LPModel(B, pr.nominal, lp.default_grid(B), 0, 1, 40.0, 0.3, tail_high=pr.bounds.w.max())
    L = bh.published_controller * pr.nominal
    from qftedu.systems import frequency_response, phase_deg

    m = 20 * np.log10(np.abs(frequency_response(L, B.w)))
    phi = phase_deg(L, B.w)
    win = np.stack([phi - 10, phi + 10], axis=1)
    return median_time(lambda: model.solve(win, m, phi, np.zeros(B.w.size)), repeat=5)


@bench("lp_design_s", "s")
def lp_design_s():
    """The whole LP design of the Bryant–Halikias problem: initial PID, sequential LP, realisation."""
    from qftedu.cases import bryant_halikias as bh
    from qftedu.shaping import linear_program

    pr = bh.problem
    return median_time(lambda: linear_program(pr.bounds, pr.nominal, u_contour=pr.u_contour), repeat=1, warmup=0)


@bench("fixed_structure_pid_s", "s", "a few seconds")
def fixed_structure_pid_s():
    """The Zolotas–Halikias PID search (≈30,000 directions, refinement, U-contour)."""
    from qftedu.cases import zolotas_halikias as zh
    from qftedu.shaping import fixed_structure

    pr = zh.problem
    pr.bounds  # noqa: B018
    return median_time(lambda: fixed_structure(pr.bounds, pr.nominal, "pid", u_contour=pr.u_contour,
                                               phase_frequencies=zh.frequencies[[0, 2, 4]]), repeat=3)


@bench("template_10_params_s", "s")
def template_10_params_s():
    """Templates of a ten-parameter plant at 8 frequencies: 2^10 vertices plus 4,000 random draws."""
    import qftedu

    names = [f"p{i}" for i in range(10)]

    def model(s, p0, p1, p2, p3, p4, p5, p6, p7, p8, p9):
        return p0 * (1 + p1 * s) / (s * (1 + p2 * s) * (1 + p3 * s + p4 * s ** 2)) * (p5 + p6 * s) / (p7 + p8 * s + p9 * s ** 2)

    plant = qftedu.UncertainPlant(model, **{n: (1.0, 2.0) for n in names})
    w = np.geomspace(0.1, 100, 8)
    return median_time(lambda: (plant.template(w, "vertices"), plant.template(w, "random", n=4000)), repeat=3)


@bench("actuator_bounds_s", "s", "<= 1")
def actuator_bounds_s():
    """Templates (the 1,024 vertices and the nominal at 41 frequencies) and every bound (margin,
    tracking, U-contour) of the hydraulic-actuator case, from scratch."""
    import qftedu
    from qftedu.cases import hydraulic_actuator as hy

    def build():
        pr = qftedu.Problem(hy.plant, hy.frequencies, margin=hy.margin, tracking=(hy.tracking_upper, hy.tracking_lower),
                            tracking_max_frequency=hy.tracking_max_frequency, template_method="vertices",
                            margin_frequencies=hy.margin_frequencies)
        pr.bounds, pr.u_contour  # noqa: B018
    return median_time(build, repeat=3)


def _design_set() -> dict:
    """qftedu.design on the benchmark set and 20 random problems (benchmarks/design_set.py)."""
    return _measured_once("design_set")


@bench("design_set_s", "s", "minutes, not hours")
def design_set_s():
    """qftedu.design on every benchmark problem, one after another (seconds in all)."""
    return sum(r["seconds"] for r in _design_set()["problems"])


@bench("design_worst_gain_ratio", "", "<= 1 (ours / published, the worst problem)")
def design_worst_gain_ratio():
    """The largest ratio of our high-frequency gain to the published controller's over the benchmark
    problems (each measured as the peak of |K(jω)|·ω^r above the highest design frequency); a
    problem with no design counts as infinite."""
    return max(float("inf") if r["ratio"] is None else r["ratio"] for r in _design_set()["problems"])


@bench("design_random_success_pct", "%", ">= 95 (validated designs of random well-posed problems)")
def design_random_success_pct():
    """The share of 20 random well-posed problems (qftedu.cases.random_problems) that qftedu.design
    returns a design for; every design it returns has passed validation."""
    return _design_set()["random"]["success_pct"]


@bench("course_execution_s", "s", "<= 300")
def course_execution_s():
    """Executing every chapter notebook from a fresh kernel (nbclient), one after another."""
    import nbformat
    from nbclient import NotebookClient

    os.environ.setdefault("MPLBACKEND", "Agg")
    t = time.perf_counter()
    for path in sorted((ROOT / "chapters").glob("*.ipynb")):
        nb = nbformat.read(path, as_version=4)
        NotebookClient(nb, timeout=600, kernel_name="python3",
                       resources={"metadata": {"path": str(path.parent)}}).execute()
    return time.perf_counter() - t


def main(argv):
    quick = "--quick" in argv
    names = [a for a in argv if not a.startswith("--")] or list(BENCHES)
    unknown = [n for n in names if n not in BENCHES]
    if unknown:
        raise SystemExit(f"unknown benchmark(s) {unknown}; known: {list(BENCHES)}")
    if quick and "course_execution_s" in names and not [a for a in argv if not a.startswith("--")]:
        names.remove("course_execution_s")
    out_path = ROOT / "benchmarks" / "results.json"
    results = json.loads(out_path.read_text()) if out_path.exists() else {}
    print(f"{'benchmark':<26s} {'value':>12s}  unit   target")
    for name in names:
        fn, unit, target = BENCHES[name]
        value = float(fn())
        results[name] = {"value": round(value, 4), "unit": unit, "target": target}
        print(f"{name:<26s} {value:12.4g}  {unit:<6s} {target}", flush=True)
    out_path.write_text(json.dumps(results, indent=2) + "\n")
    machine = {"platform": platform.platform(), "python": platform.python_version(),
               "processor": platform.processor() or platform.machine(), "cpus": os.cpu_count(),
               "numpy": np.__version__}
    (ROOT / "benchmarks" / "machine.json").write_text(json.dumps(machine, indent=2) + "\n")
    print(f"written {out_path.relative_to(ROOT)} (machine: {machine['processor']}, {machine['cpus']} CPUs)")


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    sys.path.insert(0, str(ROOT / "benchmarks"))
    main(sys.argv[1:])
