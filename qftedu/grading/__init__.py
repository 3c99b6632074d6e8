"""Release and grade the course's exercises, for instructors (nbgrader-compatible, without nbgrader).

Exercise sources in ``exercises/`` carry nbgrader's cell metadata (``nbgrader.grade_id``,
``solution``, ``grade``, ``points``) and markers: ``### BEGIN SOLUTION`` / ``### END SOLUTION``
around the model answer in answer cells, ``### BEGIN HIDDEN TESTS`` / ``### END HIDDEN TESTS``
around the tests students do not see in test cells.

* :func:`release` writes the student version: each solution replaced by a stub
  (``raise NotImplementedError()`` in code, "YOUR ANSWER HERE" in Markdown), hidden tests removed,
  outputs cleared.
* :func:`grade` runs each submission in a fresh kernel: the exercise's own cells (setup, and the
  test cells with their hidden tests, so that editing a test in a submission changes nothing) with
  the student's answer cells, matched by grade id. Each test cell that runs without error earns its
  points. An answer that raises, or a cell that runs past the timeout (the kernel is interrupted),
  costs only the questions that depend on it; a kernel that dies costs the rest of that notebook; an
  unreadable notebook gets a row of zeros with the reason. Instructors may add tests of their own
  (``extra_tests``: a folder of ``<grade_id>.py`` files appended to the test cell of that id, or
  ``<exercise>/<grade_id>.py``).

Command line: ``python -m qftedu.grading release|grade ...`` (see ``--help``).
"""
from __future__ import annotations

import csv
import re
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import nbformat

__all__ = ["release", "release_notebook", "grade", "grade_notebook", "Grade", "questions"]

_SOLUTION = re.compile(r"^[ \t]*### BEGIN SOLUTION[^\n]*\n.*?^[ \t]*### END SOLUTION[^\n]*(\n|$)", re.S | re.M)
_HIDDEN = re.compile(r"^[ \t]*### BEGIN HIDDEN TESTS[^\n]*\n.*?^[ \t]*### END HIDDEN TESTS[^\n]*(\n|$)", re.S | re.M)
_CODE_STUB = "# YOUR CODE HERE\nraise NotImplementedError()\n"
_TEXT_STUB = "YOUR ANSWER HERE\n"


def _meta(cell) -> dict:
    return cell.get("metadata", {}).get("nbgrader", {}) or {}


def questions(nb) -> list:
    """The graded (test) cells of an exercise: ``[(grade_id, points), ...]`` in notebook order."""
    out = []
    for cell in nb.cells:
        m = _meta(cell)
        if m.get("grade") and not m.get("solution"):
            out.append((m["grade_id"], float(m.get("points", 0))))
    return out


def _stub(source: str, cell_type: str) -> str:
    stub = _CODE_STUB if cell_type == "code" else _TEXT_STUB
    if not _SOLUTION.search(source):
        return stub
    def repl(m):
        indent = re.match(r"[ \t]*", m.group(0)).group(0)
        return "".join(indent + line + "\n" for line in stub.splitlines())
    return _SOLUTION.sub(repl, source)


def release_notebook(nb):
    """The student version of an exercise (a new notebook; ``nb`` is not changed)."""
    out = nbformat.reads(nbformat.writes(nb), as_version=4)
    for cell in out.cells:
        m = _meta(cell)
        if m.get("solution"):
            cell.source = _stub(cell.source, cell.cell_type)
        if m.get("grade") and not m.get("solution") and cell.cell_type == "code":
            cell.source = _HIDDEN.sub("", cell.source).rstrip() + "\n"
        if cell.cell_type == "code":
            cell.outputs, cell.execution_count = [], None
        for marker in ("### BEGIN SOLUTION", "### END SOLUTION", "### BEGIN HIDDEN TESTS", "### END HIDDEN TESTS"):
            if marker in cell.source:
                raise ValueError(f"cell {m.get('grade_id', '?')!r} keeps the marker {marker!r} outside nbgrader metadata")
    return out


def release(sources, out_dir) -> list:
    """Write the student version of each exercise source into ``out_dir``; returns the paths."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for src in map(Path, sources):
        nb = nbformat.read(src, as_version=4)
        if not questions(nb):
            raise ValueError(f"{src}: no graded cells (nbgrader metadata with grade: true)")
        path = out_dir / src.name
        nbformat.write(release_notebook(nb), path)
        written.append(path)
    return written


@dataclass
class Grade:
    """One submission's marks: ``scores`` by grade id, ``max`` by grade id, ``feedback`` lines,
    and ``reason`` if it could not be graded at all."""

    submission: str
    scores: dict = field(default_factory=dict)
    max: dict = field(default_factory=dict)
    feedback: list = field(default_factory=list)
    reason: str = ""

    @property
    def total(self) -> float:
        return sum(self.scores.values())

    @property
    def max_total(self) -> float:
        return sum(self.max.values())


def _extra(extra_tests, exercise: Path, grade_id: str) -> str:
    if extra_tests is None:
        return ""
    base = Path(extra_tests)
    for p in (base / exercise.stem / f"{grade_id}.py", base / f"{grade_id}.py"):
        if p.is_file():
            return "\n" + p.read_text()
    return ""


def _error_summary(outputs, timeout=None) -> str:
    for o in outputs:
        if o.get("output_type") == "error" and o.get("ename") == "KeyboardInterrupt" and timeout is not None:
            return f"Timeout: the cell ran past {timeout:g} s and was interrupted"
        if o.get("output_type") == "error":
            ev = str(o.get("evalue", "")).strip().splitlines()
            return f"{o.get('ename', 'Error')}: {ev[0][:200] if ev else ''}".rstrip(": ")
    return ""


def grade_notebook(exercise, submission, timeout: float = 60.0, extra_tests=None, kernel_name: str = "python3") -> Grade:
    """Grade one submission (a path) against its exercise source (a path). Never raises for a
    student's mistake: errors become zeros and feedback."""
    from nbclient import NotebookClient
    from nbclient.exceptions import DeadKernelError

    exercise, submission = Path(exercise), Path(submission)
    source = nbformat.read(exercise, as_version=4)
    qs = questions(source)
    g = Grade(submission.name, {q: 0.0 for q, _ in qs}, dict(qs))
    try:
        student = nbformat.read(submission, as_version=4)
    except Exception as err:   # unreadable JSON, not a notebook, missing file
        g.reason = f"unreadable notebook: {type(err).__name__}: {str(err).splitlines()[0][:200] if str(err) else ''}"
        g.feedback.append(g.reason)
        return g
    answers = {}
    for cell in student.get("cells", []):
        m = _meta(cell)
        if m.get("solution") and "grade_id" in m:
            answers[m["grade_id"]] = cell.get("source", "")
    # the notebook to run: the exercise's cells, with the student's answers in the answer cells
    run = nbformat.reads(nbformat.writes(source), as_version=4)
    missing = []
    for cell in run.cells:
        m = _meta(cell)
        if cell.cell_type == "code":
            cell.outputs, cell.execution_count = [], None
        if m.get("solution"):
            if m["grade_id"] in answers:
                cell.source = answers[m["grade_id"]]
            else:
                cell.source = "raise NotImplementedError('answer cell missing from the submission')\n"
                missing.append(m["grade_id"])
        elif m.get("grade") and cell.cell_type == "code":
            cell.source = cell.source + _extra(extra_tests, exercise, m["grade_id"])
    client = NotebookClient(run, timeout=timeout, kernel_name=kernel_name, allow_errors=True,
                            interrupt_on_timeout=True,
                            error_on_timeout={"ename": "Timeout", "evalue": f"the cell ran past {timeout:g} s and was interrupted",
                                              "traceback": []},
                            resources={"metadata": {"path": str(exercise.parent)}})
    died = ""
    try:
        client.execute()
    except DeadKernelError as err:
        died = f"the kernel died ({err}); later questions were not run"
    except Exception as err:   # a kernel that cannot start, a broken client: grade what ran
        died = f"execution stopped: {type(err).__name__}: {err}"
    if missing:
        g.feedback.append("answer cells missing from the submission: " + ", ".join(missing))
    for cell in run.cells:
        m = _meta(cell)
        if m.get("solution") and cell.cell_type == "code":
            err = _error_summary(cell.get("outputs", []), timeout)
            if err:
                g.feedback.append(f"answer {m['grade_id']}: {err}")
        if not (m.get("grade") and not m.get("solution") and cell.cell_type == "code"):
            continue
        q = m["grade_id"]
        ran = cell.get("execution_count") is not None
        err = _error_summary(cell.get("outputs", []), timeout)
        if ran and not err:
            g.scores[q] = g.max[q]
            g.feedback.append(f"{q}: {g.max[q]:g}/{g.max[q]:g} passed")
        else:
            why = err or ("not run: " + died if died else "not run")
            g.feedback.append(f"{q}: 0/{g.max[q]:g} {why}")
    if died:
        g.feedback.append(died)
    return g


def grade(exercise, submissions, out_csv, timeout: float = 60.0, extra_tests=None, feedback_dir=None,
          jobs: int = 1) -> list:
    """Grade every submission; write the CSV (``submission`` as given, one column per question,
    ``total``, ``max``) and a feedback file per submission (default: a ``feedback`` folder beside
    the CSV, named after the submission's path). ``jobs`` kernels run at once."""
    exercise = Path(exercise)
    source = nbformat.read(exercise, as_version=4)
    qs = [q for q, _ in questions(source)]
    if not qs:
        raise ValueError(f"{exercise}: no graded cells (nbgrader metadata with grade: true)")
    out_csv = Path(out_csv)
    out_csv.parent.mkdir(parents=True, exist_ok=True)
    fb_dir = Path(feedback_dir) if feedback_dir else out_csv.parent / "feedback"
    fb_dir.mkdir(parents=True, exist_ok=True)
    labels = [str(s) for s in submissions]
    with ThreadPoolExecutor(max_workers=max(1, int(jobs))) as pool:   # each kernel is its own process
        grades = list(pool.map(lambda s: grade_notebook(exercise, s, timeout=timeout, extra_tests=extra_tests),
                               map(Path, submissions)))
    with out_csv.open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(["submission", *qs, "total", "max"])
        for label, g in zip(labels, grades):
            g.submission = label
            writer.writerow([label, *[f"{g.scores.get(q, 0):g}" for q in qs], f"{g.total:g}", f"{g.max_total:g}"])
            lines = [f"{exercise.name} — {label}: {g.total:g} / {g.max_total:g}", *g.feedback]
            name = re.sub(r"[^A-Za-z0-9._-]+", "_", str(Path(label).with_suffix("")).strip("./")) or "submission"
            (fb_dir / f"{name}.txt").write_text("\n".join(lines) + "\n")
    return grades
