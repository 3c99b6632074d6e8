"""How fast the grader grades a class, beside the floor of any notebook grader on this machine.

* ``floor_s``: start a fresh Jupyter kernel and ``import qftedu`` in it (jupyter_client), the
  least a grader that gives each submission a fresh kernel pays; median of 3.
* ``per_submission_s``: one worker (``--jobs 1``), started once, grading correct submissions of
  exercise 06 one after another; median of 5 after the first.
* ``start_s``: that worker's start (the sandbox and the examiner, each running the setup; the
  examiner's warm-up run of the source).
* ``class_200_jobs2_min``: a class of 200 with ``--jobs 2``, from a run of 12 submissions: the
  time to the second finished submission, plus 198 more at the rate measured after it.
"""
from __future__ import annotations

import shutil
import statistics
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
EXERCISE = ROOT / "exercises" / "06-manual-loop-shaping.ipynb"


def floor_s(repeat: int = 3) -> float:
    from jupyter_client.manager import start_new_kernel

    ts = []
    for _ in range(repeat):
        t = time.perf_counter()
        km, kc = start_new_kernel(kernel_name="python3")
        try:
            reply = kc.execute_interactive("import qftedu", timeout=300)
            assert reply["content"]["status"] == "ok", reply["content"]
            ts.append(time.perf_counter() - t)
        finally:
            kc.stop_channels()
            km.shutdown_kernel(now=True)
    return statistics.median(ts)


def measure() -> dict:
    from qftedu import grading
    from qftedu.grading.exercise import Exercise
    from qftedu.grading.worker import Limits, Worker

    out = {"floor_s": floor_s()}
    ex = Exercise.read(EXERCISE)
    w = Worker(ex, "auto", Limits(timeout=120), warm=True)
    t = time.perf_counter()
    w._start()
    out["start_s"] = time.perf_counter() - t
    ts = []
    try:
        for _ in range(6):
            t = time.perf_counter()
            g = w.grade(EXERCISE)
            ts.append(time.perf_counter() - t)
            assert g.total == g.max_total, g.feedback
    finally:
        w.close()
    out["per_submission_s"] = statistics.median(ts[1:])
    out["first_submission_s"] = ts[0]
    out["sandbox"] = w.kind
    tmp = Path(tempfile.mkdtemp(prefix="qftedu-bench-grading-"))
    try:
        subs = []
        for i in range(12):
            p = tmp / f"student{i:02d}.ipynb"
            shutil.copy(EXERCISE, p)
            subs.append(p)
        t0 = time.time()
        grades = grading.grade(EXERCISE, subs, tmp / "grades.csv", timeout=120, jobs=2)
        assert all(g.total == g.max_total for g in grades)
        done = sorted((tmp / "feedback" / grading._feedback_name(str(p))).stat().st_mtime for p in subs)
        rate = (len(done) - 2) / (done[-1] - done[1])
        out["class_12_jobs2_s"] = done[-1] - t0
        out["class_200_jobs2_min"] = ((done[1] - t0) + 198 / rate) / 60
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    out["ratio"] = out["per_submission_s"] / out["floor_s"]
    return out


def table(r: dict) -> str:
    return (f"grading exercise 06 ({r['sandbox']} sandbox): {r['per_submission_s']:.2f} s a submission with --jobs 1 "
            f"(first {r['first_submission_s']:.2f} s, worker start {r['start_s']:.1f} s); floor (fresh kernel + "
            f"import qftedu) {r['floor_s']:.2f} s; ratio {r['ratio']:.2f}; 12 with --jobs 2 in {r['class_12_jobs2_s']:.0f} s; "
            f"a class of 200 with --jobs 2: {r['class_200_jobs2_min']:.1f} min")


if __name__ == "__main__":
    import json

    r = measure()
    print(table(r))
    print(json.dumps(r, indent=2))
