"""Figures in a live notebook: a cell that is run again closes the figures its last run opened.

With the ipympl backend every figure stays open (it is a live widget) until it is closed, and
pyplot numbers new figures after the open ones. Re-running a cell (or *Run All*) therefore left the
old figures of that cell open: the figure numbers counted up, memory grew, and after a few runs
matplotlib warned "More than 20 figures have been opened". JupyterLab clears a cell's output when
the cell is run again, so its old figures (plots, and the views of the course widgets' figures,
which are not pyplot's) are shown nowhere: :func:`close_figures_on_rerun` closes them then. Cells are known by the id the front end sends
(``cell_id``); a kernel driven without one (nbval, nbconvert, Voila run each cell once) is left as is.
"""
from __future__ import annotations

_HOOKED = "_qftedu_close_figures_on_rerun"


def close_figures_on_rerun(ip) -> None:
    """Register, once per IPython shell ``ip``, the hooks that close a cell's figures of its
    previous run when the cell runs again."""
    if getattr(ip, _HOOKED, None) is not None:
        return
    import matplotlib.pyplot as plt

    from .widgets._view import FigureView

    opened: dict[str, list] = {}      # cell id → the figures its last run opened
    before: dict[str, set] = {}

    def pre_run_cell(info):
        cell = getattr(info, "cell_id", None)
        if not cell:
            return
        for fig in opened.pop(cell, []):
            if isinstance(fig, FigureView):
                fig.close()
            else:
                plt.close(fig)
        before[cell] = set(map(id, _open_figures()))

    def post_run_cell(result):
        cell = getattr(getattr(result, "info", None), "cell_id", None)
        if not cell or cell not in before:
            return
        old = before.pop(cell)
        opened[cell] = [f for f in _open_figures() if id(f) not in old]

    ip.events.register("pre_run_cell", pre_run_cell)
    ip.events.register("post_run_cell", post_run_cell)
    setattr(ip, _HOOKED, (pre_run_cell, post_run_cell))


def _open_figures():
    """pyplot's open figures and the course widgets' open figure views."""
    from matplotlib._pylab_helpers import Gcf

    from .widgets._view import FigureView

    return [m.canvas.figure for m in Gcf.get_all_fig_managers()] + FigureView.open_views()


def hide_figure_headers() -> None:
    """pyplot figures opened from now on show no ipympl header: its "Figure N" counts the figures
    opened, which tells a reader nothing (matplotlib's ``figure.hooks``, run on every new figure)."""
    import matplotlib as mpl

    hook = f"{__name__}:_without_header"
    if hook not in mpl.rcParams["figure.hooks"]:
        mpl.rcParams["figure.hooks"] = [*mpl.rcParams["figure.hooks"], hook]


def _without_header(fig) -> None:
    if hasattr(fig.canvas, "header_visible"):      # an ipympl canvas
        fig.canvas.header_visible = False
