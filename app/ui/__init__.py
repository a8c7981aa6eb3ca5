"""The explorer's page: its state, controls, plots, cards and the page built from them
(no server runtime: :mod:`app.serve` wires each session)."""
