"""Which tolerance to tighten: variance-based global sensitivity (Sobol indices).

The one-at-a-time tornado moves one part at a time; under real spreads the parts move
together and interact. The first-order index ``S1`` of a part is the share of the output's
variance it explains alone, the total index ``ST`` its share with every interaction it takes
part in (Saltelli 2010). Computed with SALib (an optional extra, ``pip install
'vibring[explore]'``): Saltelli's extension of Sobol sampling (``N (D + 2)`` builds for ``D``
spread parts), the builds evaluated as built (:func:`~vibring_core.tolerance` with explicit
``builds``: the circuit fixed as built), then SALib's Sobol analysis, with bootstrap
confidence intervals. Outputs: the peak FT and the yield indicator (1 for a build passing every
check without a warning, else 0).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .design import Design

#: The outputs analysed: name → (unit, meaning).
SOBOL_OUTPUTS = {"peak_ft_db": ("dB", "peak FT"),
                 "sound": ("-", "yield")}  # 1 for a build passing every check unwarned


def _salib():
    try:
        from SALib.analyze import sobol as analyze
        from SALib.sample import sobol as sampler
    except ImportError:
        raise ImportError("Sobol indices need SALib: pip install 'vibring[explore]'") from None
    return sampler, analyze


def spread_problem(design: Design, spreads: dict) -> dict:
    """SALib's problem of the spreads: each part's distribution around its value in the
    built design (normal: mean and standard deviation; uniform: the range), SI."""
    from .study import compute_spectra
    from .tolerancing import KINDS, SPREAD_PARAMETERS

    p = design.validate()
    nominal = compute_spectra(design)
    names, bounds, dists = [], [], []
    for name, spread in spreads.items():
        if name not in SPREAD_PARAMETERS:
            raise ValueError(f"spreads: {name} cannot spread; give one of "
                             f"{', '.join(SPREAD_PARAMETERS)}")
        kind, width, *rest = spread
        if kind not in KINDS:
            raise ValueError(f"spreads[{name!r}]: kind must be one of {', '.join(KINDS)}; "
                             f"got {kind!r}")
        if name in ("resistance", "inductance", "negative_capacitance"):
            circuit = nominal.circuit
            value = (nominal.derived.r_l_ohm if circuit is None and name == "resistance"
                     else None if circuit is None else getattr(circuit, name))
        else:
            value = p[name]
        if value is None:
            raise ValueError(f"spreads: {name} needs a design that has it")
        scale = float(width) if rest and rest[0] == "absolute" else float(width) * float(value)
        if not scale > 0:
            raise ValueError(f"spreads[{name!r}]: the width must be positive; got {width!r}")
        names.append(name)
        if kind == "normal":
            bounds.append([float(value), scale])
            dists.append("norm")
        else:
            bounds.append([float(value) - scale, float(value) + scale])
            dists.append("unif")
    if not names:
        raise ValueError("Sobol indices need at least one spread")
    return {"num_vars": len(names), "names": names, "bounds": bounds, "dists": dists}


def sobol_of(function, problem: dict, n: int = 1024, seed: int = 0) -> dict:
    """First-order and total Sobol indices of ``function`` (rows ``(N (D+2), D)`` → values)
    over SALib's ``problem``: ``{name: {"S1", "S1_conf", "ST", "ST_conf"}}`` per output, or
    ``None`` for an output that does not vary (no variance to share out)."""
    sampler, analyze = _salib()
    if (isinstance(n, bool) or not isinstance(n, (int, np.integer))
            or not 64 <= n <= 65536 or n & (n - 1)):
        raise ValueError(f"n must be a power of two in [64, 65536]; got {n!r}")
    # A copy each: SALib's sampler writes a "groups" entry into the problem, and with pandas
    # 3 its analysis (SALib ≤ 1.5) takes the names only as an array (pd.unique refuses a
    # list), which its sampler in turn cannot take (it tests them for truth).
    x = sampler.sample(dict(problem), int(n), calc_second_order=False, seed=seed)
    for_analysis = {**problem, "names": np.array(problem["names"], dtype=object)}
    for_analysis.pop("groups", None)
    outputs = function(x)
    if not isinstance(outputs, dict):
        outputs = {"y": outputs}
    out = {}
    for key, y in outputs.items():
        y = np.asarray(y, dtype=float)
        if not np.isfinite(y).all() or np.var(y) == 0.0:
            out[key] = None
            continue
        r = analyze.analyze(dict(for_analysis), y, calc_second_order=False, seed=seed)
        out[key] = {name: {"S1": float(r["S1"][i]), "S1_conf": float(r["S1_conf"][i]),
                           "ST": float(r["ST"][i]), "ST_conf": float(r["ST_conf"][i])}
                    for i, name in enumerate(problem["names"])}
    return out


@dataclass(frozen=True)
class SobolResult:
    """Sobol indices of the built design under its spreads (:func:`sobol_indices`)."""

    indices: dict
    spreads: dict
    n: int
    builds: int

    def sentence(self, output: str = "peak_ft_db", labels: dict | None = None) -> str:
        """What the indices mean, in one sentence (``labels``: a part's name as shown, e.g.
        its symbol)."""
        idx = self.indices.get(output)
        meaning = SOBOL_OUTPUTS[output][1]
        if idx is None:
            return f"The {meaning} does not vary under these spreads: nothing to share out."
        name, top = max(idx.items(), key=lambda kv: kv[1]["S1"])
        name = (labels or {}).get(name, name)
        together = 1.0 - sum(v["S1"] for v in idx.values())
        text = (f"{100 * top['S1']:.0f} % of the {meaning}'s variance comes from {name} alone "
                f"({100 * top['ST']:.0f} % with its interactions)")
        if together > 0.05:
            text += f"; {100 * together:.0f} % from parts acting together"
        return text + "."

    def to_dict(self) -> dict:
        return {"indices": self.indices, "n": self.n, "builds": self.builds,
                "spreads": {k: list(v) for k, v in self.spreads.items()},
                "sentences": {k: self.sentence(k) for k in self.indices}}


def sobol_indices(design: Design, spreads: dict, n: int = 1024, seed: int = 0
                  ) -> SobolResult:
    """Sobol indices (first-order and total) of the peak FT and of the yield indicator of
    ``design`` built under ``spreads`` (module docstring).

    Parameters
    ----------
    design : Design
    spreads : dict
        As :func:`~vibring_core.tolerance` takes them.
    n : int
        Saltelli base samples, a power of two in [64, 65536]: ``n (D + 2)`` builds.

    Raises
    ------
    ValueError
        A bad spread or ``n``. ImportError without SALib.
    """
    from .robust import local_grid
    from .tolerancing import tolerance

    _salib()
    problem = spread_problem(design, spreads)
    grid = local_grid(design)
    count = [0]

    def evaluate(x):
        builds = {}
        for i, name in enumerate(problem["names"]):
            low, high = Design.param[name].bounds
            builds[name] = np.clip(x[:, i], low, high)
        count[0] = x.shape[0]
        t = tolerance(design, {}, builds=builds, frequency_hz=grid)
        return {"peak_ft_db": t.metrics["peak_ft_db"],
                "sound": (np.asarray(t.metrics["verdict"]) == 0).astype(float)}

    indices = sobol_of(evaluate, problem, n=n, seed=seed)
    return SobolResult(indices=indices, spreads=dict(spreads), n=n, builds=count[0])
