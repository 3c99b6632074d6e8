"""Execute notebooks from a fresh kernel and store the outputs of their golden cells only.

    .venv/bin/python tools/refresh_golden.py chapters/02-nichols-chart.ipynb ...

Golden cells (tags ``keep_output`` and ``nbval-check-output``) keep what they printed (and their
execution count, without which nbval treats them as never run), so
`make test` (nbval) fails when a number a chapter teaches changes; every other cell is committed
without output. Run it after editing a notebook, then review the printed numbers in the diff.
"""
from __future__ import annotations

import sys
from pathlib import Path

import nbformat
from nbclient import NotebookClient


def refresh(path: Path) -> None:
    nb = nbformat.read(path, as_version=4)
    NotebookClient(nb, timeout=600, kernel_name="python3",
                   resources={"metadata": {"path": str(path.parent)}}).execute()
    for cell in nb.cells:
        if cell.cell_type != "code":
            continue
        tags = cell.metadata.get("tags", [])
        if "keep_output" not in tags:  # golden cells keep output and count (nbval needs both)
            cell.outputs = []
            cell.execution_count = None
        cell.metadata.pop("execution", None)
    nb.metadata.pop("widgets", None)
    nbformat.write(nb, path)
    print(f"refreshed {path}")


if __name__ == "__main__":
    for arg in sys.argv[1:]:
        refresh(Path(arg))
