"""The page's figures share their stateless default models (issue 26: a lighter page) and
draw as before."""

from bokeh.models import AllIndices, Axis, ColumnDataSource, GlyphRenderer, UnionRenderers
from bokeh.plotting import figure

from app.ui.figures import share_stateless


def _figures():
    out = []
    for y_axis in ("log", "linear", "log"):
        fig = figure(x_axis_type="log", y_axis_type=y_axis)
        fig.line([1, 10], [1, 2])
        fig.line([1, 10], [2, 3])
        out.append(fig)
    return out


def _models(figures):
    return {m.id for fig in figures for m in fig.references()}


def test_figures_share_one_instance_of_each_equal_stateless_model():
    figures = _figures()
    before = len(_models(figures))
    saved = share_stateless(*figures)
    assert saved > 0 and len(_models(figures)) == before - saved
    axes = [a for fig in figures for a in fig.references() if isinstance(a, Axis)]
    log_x = [a for a in axes if a in [fig.xaxis[0] for fig in figures]]
    assert len({id(a.ticker) for a in log_x}) == 1  # three log x axes, one LogTicker
    assert len({id(a.major_label_policy) for a in axes}) == 1
    filters = {id(r.view.filter) for fig in figures for r in fig.renderers
               if isinstance(r, GlyphRenderer)}
    policies = {id(m.selection_policy) for fig in figures for m in fig.references()
                if isinstance(m, ColumnDataSource)}
    assert len(filters) == 1 and len(policies) == 1
    assert isinstance(figures[0].renderers[0].view.filter, AllIndices)
    assert isinstance(figures[0].renderers[0].data_source.selection_policy, UnionRenderers)


def test_models_with_other_settings_stay_their_own():
    figures = _figures()
    figures[1].xaxis[0].ticker.num_minor_ticks = 4  # no longer the same ticker
    share_stateless(*figures)
    tickers = [fig.xaxis[0].ticker for fig in figures]
    assert tickers[0] is tickers[2] and tickers[1] is not tickers[0]
    assert tickers[1].num_minor_ticks == 4 and tickers[0].num_minor_ticks == 10


def test_the_explorer_s_figures_share_them():
    from app.ui.explorer import Explorer

    e = Explorer()
    figures = [v.figure for v in e.plots.views.values()]
    assert len({id(f.xaxis[0].ticker) for f in figures}) == 1
    assert len({id(f.yaxis[0].major_label_policy) for f in figures}) == 1
