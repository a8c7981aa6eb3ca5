"""The design map's cells out of the figure: its regions as rectangles and outline for the
figure's glyphs (pure numpy), and a map's sweep as netCDF bytes for its download."""

from __future__ import annotations

import numpy as np


def runs(mask: np.ndarray, xs: np.ndarray, ys: np.ndarray) -> dict[str, list]:
    """The cells where ``mask`` holds (rows along ``ys``) as rectangles, one per run of cells
    in a row: ``left/right/bottom/top`` for ``quad`` (a few dozen, not one per cell)."""
    ny, nx = mask.shape
    dx = (xs[-1] - xs[0]) / (nx - 1) if nx > 1 else 1.0
    dy = (ys[-1] - ys[0]) / (ny - 1) if ny > 1 else 1.0
    out = {"left": [], "right": [], "bottom": [], "top": []}
    padded = np.pad(mask, ((0, 0), (1, 1)), constant_values=False).astype(np.int8)
    step = np.diff(padded, axis=1)  # +1 where a run starts, -1 after it ends
    for j in range(ny):
        starts, ends = np.flatnonzero(step[j] == 1), np.flatnonzero(step[j] == -1)
        for a, b in zip(starts, ends):
            out["left"].append(float(xs[a] - dx / 2))
            out["right"].append(float(xs[b - 1] + dx / 2))
            out["bottom"].append(float(ys[j] - dy / 2))
            out["top"].append(float(ys[j] + dy / 2))
    return out


def outline(mask: np.ndarray, xs: np.ndarray, ys: np.ndarray) -> dict[str, np.ndarray]:
    """The boundary of the cells where ``mask`` holds (rows along ``ys``): the cell edges
    between a cell inside and one outside, as ``x0, y0, x1, y1`` arrays for ``segment``."""
    ny, nx = mask.shape
    dx = (xs[-1] - xs[0]) / (nx - 1) if nx > 1 else 1.0
    dy = (ys[-1] - ys[0]) / (ny - 1) if ny > 1 else 1.0
    x_edges = np.concatenate([[xs[0] - dx / 2], xs + dx / 2])
    y_edges = np.concatenate([[ys[0] - dy / 2], ys + dy / 2])
    padded = np.pad(mask, 1, constant_values=False)
    # vertical edges between horizontally adjacent cells that differ: (ny, nx + 1)
    j, i = np.nonzero(padded[1:-1, 1:] != padded[1:-1, :-1])
    # horizontal edges between vertically adjacent cells that differ: (ny + 1, nx)
    k, m = np.nonzero(padded[1:, 1:-1] != padded[:-1, 1:-1])
    return {"x0": np.concatenate([x_edges[i], x_edges[m]]),
            "y0": np.concatenate([y_edges[j], y_edges[k]]),
            "x1": np.concatenate([x_edges[i], x_edges[m + 1]]),
            "y1": np.concatenate([y_edges[j + 1], y_edges[k]])}


def netcdf_bytes(dataset) -> bytes:
    """A dataset as the bytes of a netCDF file (netCDF-3, scipy's writer: no file on disk)."""
    return bytes(dataset.to_netcdf(engine="scipy"))
