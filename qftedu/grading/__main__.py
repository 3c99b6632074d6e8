"""``python -m qftedu.grading release EXERCISE.ipynb... --out DIR``
``python -m qftedu.grading grade EXERCISE.ipynb SUBMISSION.ipynb... --out grades.csv [--timeout S] [--jobs N]
[--extra-tests DIR] [--sandbox auto|unshare|bwrap|none] [--memory MiB] [--resume]``"""
from __future__ import annotations

import argparse
import sys

from . import grade, release


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m qftedu.grading", description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="command", required=True)
    r = sub.add_parser("release", help="write student versions: solutions stubbed, hidden tests removed, outputs cleared")
    r.add_argument("exercises", nargs="+")
    r.add_argument("--out", required=True, help="folder for the student versions")
    g = sub.add_parser("grade", help="grade submissions in a sandbox; a CSV row and a feedback file each")
    g.add_argument("exercise", help="the exercise source (with solutions and hidden tests)")
    g.add_argument("submissions", nargs="+")
    g.add_argument("--out", required=True, help="the CSV to write")
    g.add_argument("--timeout", type=float, default=60.0, help="seconds per cell (default 60)")
    g.add_argument("--extra-tests", default=None, help="folder of <grade_id>.py tests appended to the test cells")
    g.add_argument("--feedback", default=None, help="folder for feedback files (default: feedback/ beside the CSV)")
    g.add_argument("--jobs", type=int, default=1, help="submissions graded at once (one worker each)")
    g.add_argument("--sandbox", default="auto", choices=["auto", "unshare", "bwrap", "none"],
                   help="where students' code runs (default: unshare as root, else bubblewrap, else none with a warning)")
    g.add_argument("--memory", type=float, default=2048, help="MiB of memory a submission may use (default 2048)")
    g.add_argument("--resume", action="store_true", help="keep the rows the CSV has and grade only the others")
    a = ap.parse_args(argv)
    if a.command == "release":
        for p in release(a.exercises, a.out):
            print(f"released {p}")
        return 0
    grades = grade(a.exercise, a.submissions, a.out, timeout=a.timeout, extra_tests=a.extra_tests, feedback_dir=a.feedback,
                   jobs=a.jobs, sandbox=a.sandbox, memory=int(a.memory * 2 ** 20), resume=a.resume)
    for gr in grades:
        print(f"{gr.submission}: {gr.total:g}/{gr.max_total:g}" + (f" ({gr.reason})" if gr.reason else ""))
    print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
