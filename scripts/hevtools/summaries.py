"""What the scripts compute across the summaries of several runs (each run's ``summary.json``,
written by :func:`hevtools.cosim.write_outputs` or hevcosim, and the summaries collected in
``compare.json``): the fuel density that runs fitted together share, and the SAE J1711-style fit
of fuel mass against net battery energy change (compare.py's ``--soc-fit``; evaluate.py and
sdp_eval.py fit the same way)."""
from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np

from .cosim import UsageError


def fuel_density_of(summaries: Sequence[Mapping]) -> float:
    """The fuel density, kg/l, of runs whose fuel is fitted together: their plant's, which must
    be one. Raises :class:`hevtools.cosim.UsageError` for a summary without it (written before
    the plant reported it) or for runs of vehicles with different fuels."""
    densities = set()
    for s in summaries:
        if "fuel_density_kg_per_l" not in s:
            raise UsageError(f"the summary of {s.get('cycle', '?')} {s.get('strategy', '?')} has "
                             "no fuel_density_kg_per_l (an older run): run it again")
        densities.add(s["fuel_density_kg_per_l"])
    if len(densities) != 1:
        raise UsageError(f"the runs fitted together have different fuel densities: "
                         f"{sorted(densities)} kg/l")
    return densities.pop()


def j1711_fit(points: Sequence[tuple[float, float, float]], distance_km: float,
              fuel_density_kg_per_l: float) -> dict:
    """SAE J1711-style fit of fuel mass (kg) against net battery energy change (J) over runs from
    several initial SOCs: ``points`` are (soc_init, dE_J, fuel_kg). Returns the slope (kg/J), the
    fuel at dE = 0 and its l/100 km over ``distance_km``, and the fit's largest residual (the
    ``j1711_*`` keys compare.py adds to a summary)."""
    d_e = np.array([p[1] for p in points])
    fuel = np.array([p[2] for p in points])
    slope, intercept = np.polyfit(d_e, fuel, 1)
    residual = fuel - (slope * d_e + intercept)
    return {
        "j1711_soc_init": [p[0] for p in points],
        "j1711_battery_energy_change_j": d_e.tolist(),
        "j1711_fuel_kg": fuel.tolist(),
        "j1711_slope_kg_per_j": float(slope),
        "j1711_fuel_kg_at_zero": float(intercept),
        "j1711_max_residual_kg": float(np.abs(residual).max()),
        "fuel_l_per_100km_j1711": float(intercept / fuel_density_kg_per_l / (distance_km / 100.0)),
    }
