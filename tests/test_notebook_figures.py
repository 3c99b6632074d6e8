"""A cell run again closes the figures its previous run opened; new figures show no "Figure N"
header (qftedu/_notebook.py). IPython's events are played by hand, as a kernel fires them around
each cell: pre_run_cell(info), the cell, post_run_cell(result)."""
from types import SimpleNamespace

import matplotlib as mpl
import matplotlib.pyplot as plt

from qftedu import _notebook
from qftedu.widgets import NicholsExplorer


class Events:
    def __init__(self):
        self.hooks = {}

    def register(self, name, f):
        self.hooks.setdefault(name, []).append(f)

    def trigger(self, name, arg):
        for f in self.hooks.get(name, []):
            f(arg)


def shell():
    ip = SimpleNamespace(events=Events())
    _notebook.close_figures_on_rerun(ip)
    return ip


def run(ip, cell_id, body):
    info = SimpleNamespace(cell_id=cell_id)
    ip.events.trigger("pre_run_cell", info)
    out = body()
    ip.events.trigger("post_run_cell", SimpleNamespace(info=info))
    return out


def test_a_cell_run_again_closes_its_old_figures_and_only_those():
    ip = shell()
    other = run(ip, "b", lambda: plt.figure())
    for _ in range(25):                     # 25 runs: never more than 20 figures open
        fig = run(ip, "a", lambda: plt.subplots()[0])
    views = []
    for _ in range(2):                      # a widget's figure too (its view: not a pyplot figure)
        widget = run(ip, "w", NicholsExplorer)
        views.append(widget.view)
    open_ = set(plt.get_fignums())
    assert open_ == {other.number, fig.number}
    assert views[0].comm is None and views[1].comm is not None


def test_cells_without_an_id_are_left_alone():
    """nbval, nbconvert and Voila send no cell id; they run each cell once."""
    ip = shell()
    figs = [run(ip, None, lambda: plt.figure()) for _ in range(3)]
    assert set(plt.get_fignums()) >= {f.number for f in figs}


def test_hooks_are_registered_once():
    ip = shell()
    _notebook.close_figures_on_rerun(ip)
    assert len(ip.events.hooks["pre_run_cell"]) == len(ip.events.hooks["post_run_cell"]) == 1


def test_new_figures_show_no_header():
    with mpl.rc_context():
        _notebook.hide_figure_headers()
        _notebook.hide_figure_headers()
        hooks = mpl.rcParams["figure.hooks"]
        assert hooks.count("qftedu._notebook:_without_header") == 1
        canvas = SimpleNamespace(header_visible=True)          # what an ipympl canvas has
        _notebook._without_header(SimpleNamespace(canvas=canvas))
        assert canvas.header_visible is False
        plt.figure()                                            # an Agg canvas: left as it is
