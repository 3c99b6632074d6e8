import matplotlib.pyplot as plt
import numpy as np

from qftedu import nichols, plotting


def test_nichols_chart_draws_grid_and_critical_points():
    ax = plotting.nichols_chart(phase_range=(-540, 0))
    # critical points at −180° and −540°
    crit = [l for l in ax.lines if l.get_marker() == "+"]
    assert sorted(l.get_xdata()[0] for l in crit) == [-540, -180]
    assert ax.get_xlim() == (-540, 0)
    plt.close(ax.figure)


def test_nichols_line_repeats_every_360():
    """One artist holds every copy, NaN-separated, each the curve shifted by a multiple of 360°."""
    fig, ax = plt.subplots()
    line = plotting.NicholsLine(ax, [-200, -100], [1, 2])
    assert len(line.lines) == 1
    x, y = line.lines[0].get_data()
    copies = np.split(x, np.flatnonzero(np.isnan(x)))
    starts = sorted(c[~np.isnan(c)][0] for c in copies)
    assert np.allclose(starts, [-920, -560, -200, 160, 520])
    assert np.allclose(y[~np.isnan(y)], np.tile([1, 2], 5))
    line.set_data([-10, -20], [0, 0])
    np.testing.assert_array_equal(line.get_data()[0], [-10, -20])
    x = line.lines[0].get_xdata()
    assert np.allclose(x[~np.isnan(x)], np.concatenate([np.array([-10, -20]) + sh for sh in (-720, -360, 0, 360, 720)]))
    plt.close(fig)


def test_plot_loop_uses_exact_coordinates(s):
    fig, ax = plt.subplots()
    L = 10 / (s * (s + 1))
    curve, dots = plotting.plot_loop(ax, L, w=[0.1, 1, 10], markers=[1.0])
    p, m = nichols.nichols_coordinates(L, [0.1, 1, 10])
    np.testing.assert_allclose(curve.get_data()[0], p)
    np.testing.assert_allclose(dots.get_data()[1], [20 * np.log10(10 / np.sqrt(2))])
    plt.close(fig)


def test_compress_keeps_direction_and_inner_points():
    z = np.array([0.5 + 0.5j, -3.0, 100j])
    c = plotting.compress(z, radius=2.0)
    assert c[0] == z[0]
    np.testing.assert_allclose(np.angle(c), np.angle(z))
    np.testing.assert_allclose(np.abs(c[1:]), 2 * (1 + np.log(np.abs(z[1:]) / 2)))


def test_nyquist_data_is_the_frequency_response_and_its_mirror(s):
    L = 4 / ((s + 1) * (s + 2))
    w = np.array([0.1, 1.0, 5.0])
    pos, neg = plotting.nyquist_data(L, w=w)
    direct = np.array([complex(L(1j * x)) for x in w])
    np.testing.assert_allclose(pos, direct)
    np.testing.assert_allclose(neg, np.conj(direct))


def test_design_points_colour_each_dot_like_its_bound_and_mark_met_by_shape():
    from matplotlib.colors import to_rgba

    fig, ax = plt.subplots()
    dots = plotting.design_points(ax, [-100, -150, -200], [10, 0, -5], [True, False, True], labels=[0.1, 2, 5])
    met, bad = dots.met_artist.get_offsets(), dots.violated_artist.get_offsets()
    # the same colour for a frequency whether met or violated: its bound's C{i}
    for art in (dots.met_artist, dots.violated_artist):
        np.testing.assert_allclose(art.get_facecolors(), [to_rgba(f"C{i}") for i in range(3)])
    assert np.isfinite(met[[0, 2]]).all() and np.isnan(met[1]).all()
    assert np.isnan(bad[[0, 2]]).all() and np.allclose(bad[1], [-150, 0])
    # markers differ in shape: a circle for met, a cross for violated
    assert dots.met_artist.get_paths()[0] is not dots.violated_artist.get_paths()[0]
    assert len(dots.met_artist.get_paths()[0].vertices) != len(dots.violated_artist.get_paths()[0].vertices)
    dots.update([-90, -120, -130], [1, 2, 3], [False, True, True])     # in place
    assert np.isnan(dots.met_artist.get_offsets()[0]).all() and np.allclose(dots.violated_artist.get_offsets()[0], [-90, 1])
    assert dots.labels[1].xy == (-120, 2)
    handles = dots.legend_handles()
    assert [h.get_marker() for h in handles] == ["o", "X"] and all(h.get_markerfacecolor() == "0.6" for h in handles)
    plt.close(fig)
