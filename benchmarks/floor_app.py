"""The framework floor: a bare Panel app with one slider, one 2001-point Bokeh line and one
text pane, updated the way the explorer updates (source assigned in place, under hold)."""

import sys

import numpy as np
import panel as pn
from bokeh.models import ColumnDataSource
from bokeh.plotting import figure

F = np.geomspace(10.0, 10_000.0, 2001)


def create():
    slider = pn.widgets.FloatSlider(start=0.05, end=0.99, step=0.01, value=0.7,
                                    label="κ, stack coupling factor [-]")
    source = ColumnDataSource({"f": F, "y": np.sin(F / 1000.0)}, name="source_ft")
    fig = figure(x_axis_type="log", height=300, width=700, name="plot_stiffness")
    fig.line("f", "y", source=source)
    text = pn.pane.HTML('<b id="peak-ft">Peak FT: 0.70 dB</b>', name="headline")

    def update(event):
        with pn.io.hold():
            source.data.update(y=np.sin(F / 1000.0) * event.new)
            text.object = f'<b id="peak-ft">Peak FT: {event.new:.2f} dB</b>'

    slider.param.watch(update, "value")
    return pn.Column(slider, pn.pane.Bokeh(fig), text)


if __name__ == "__main__":
    port = int(sys.argv[1])
    pn.serve({"/": create}, port=port, address="127.0.0.1", show=False, verbose=False,
             websocket_origin=[f"127.0.0.1:{port}"], liveness=True)
