"""Every figure a chapter or exercise draws fits a notebook cell on a laptop: at most 9.6 in wide
(960 px at the course style's 100 dpi; JupyterLab's output area on a 1400-px window with the file
browser open is about 970 px). Widgets check their own (qftedu/widgets/_layout.py)."""
import json
import re
from pathlib import Path

import pytest

from qftedu.widgets._layout import NOTEBOOK_WIDTH_IN

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted([*ROOT.glob("chapters/*.ipynb"), *ROOT.glob("exercises/*.ipynb"), ROOT / "index.ipynb"])
FIGSIZE = re.compile(r"figsize\s*=\s*\(\s*([\d.]+)\s*,")


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: str(p.relative_to(ROOT)))
def test_figures_fit_a_laptop_cell(path):
    cells = json.loads(path.read_text())["cells"]
    wide = [(i, m.group(0)) for i, c in enumerate(cells) if c["cell_type"] == "code"
            for m in FIGSIZE.finditer("".join(c["source"])) if float(m.group(1)) > NOTEBOOK_WIDTH_IN]
    assert not wide, f"figures wider than {NOTEBOOK_WIDTH_IN} in (cell, size): {wide}"
