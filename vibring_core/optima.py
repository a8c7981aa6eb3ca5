"""The nominal and the robust optimum side by side (:func:`side_by_side`): the optimiser's
design (:func:`~vibring_core.optimise`, every check passing) and the robust search's
(:func:`~vibring_core.robust.optimise_robust`), each evaluated on the same builds."""

from __future__ import annotations

from .design import Design
from .checks import design_checks
from .optimisation import optimise
from .robust import evaluate_builds, optimise_robust, robust_score
from .study import compute_spectra


def side_by_side(design: Design, spreads: dict, free=Design.optimiser_free(),
                 objective: str = "peak_ft_db", robust: str = "yield", builds: int = 500,
                 bounds: dict | None = None, seed: int = 0) -> dict:
    """The nominal optimum (:func:`~vibring_core.optimise`, every check passing) and the
    robust one, each with its nominal value and its builds' yield and percentiles (the same
    draws for both)."""
    nominal = optimise(design, free=free, objective=objective, bounds=bounds, seed=seed)
    robust_result = optimise_robust(design, spreads, free=free, objective=objective,
                                    robust=robust, builds=builds, bounds=bounds, seed=seed)

    def row(d: Design, binding=()) -> dict:
        t = evaluate_builds(d, spreads, builds, seed)
        _, share, value = robust_score(t, objective, robust)
        spectra = compute_spectra(d)
        nominal_value = getattr(spectra.summary, objective)
        # The margins: each check's value against its limit, as the design is (nominal).
        checks = [{"id": c.id, "status": c.status, "value": c.value, "limit": c.limit,
                   "margin": c.margin, "unit": c.unit}
                  for c in design_checks(d, spectra) if c.limit is not None]
        return {"inputs": {n: getattr(d, n) for n in free}, "value": nominal_value,
                "yield_sound": share, "percentiles": list(t.percentiles[objective]),
                "robust_value": value, "binding": list(binding), "checks": checks}

    return {"objective": objective, "robust": robust, "builds": builds,
            "spreads": {k: list(v) for k, v in spreads.items()},
            "nominal": row(nominal.design, nominal.binding),
            "robust_optimum": row(robust_result.design),
            "evaluations": {"nominal": nominal.evaluations,
                            "robust": robust_result.evaluations}}
