"""The sweep specification: a TOML file with the base scenario, the parameter distributions,
the number of samples, the sampling plan and the seed (docs/guides/sweeps.md).

::

    [sweep]
    name = "default"
    samples = 4000
    plan = "sobol"              # sobol | lhs | random
    seed = 20261216
    chunk = 250                 # scenarios per task

    [base]
    correction = "paper"        # the t_p correction: paper | smooth
    swing_control = true        # k_theta of the design (false: 0)
    [base.plant_options]        # any crane_servo.sim.options.PlantOptions field
    friction_model = "stick_slip"

    [parameters.mass_kg]
    dist = "uniform"
    low = 0.4
    high = 1.6

Parameters (:data:`PARAMETERS`) and distributions (:data:`DISTRIBUTIONS`: ``uniform``
``low``/``high``; ``normal`` ``mean``/``std``; ``lognormal`` ``median``/``sigma`` (of the
log); ``discrete`` ``values`` (and optional ``weights``); ``normal`` and ``lognormal`` take
optional ``low``/``high`` bounds: truncated, not clipped). Every refusal is one line
``FILE: FIELD: RULE`` (:class:`~crane_servo.errors.ConfigError`).
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from ...errors import ConfigError
from ...files.limits import (FACTOR_RANGE, INT64_MAX, MASS_MAX_KG, NOISE_MAX_COUNTS,
                             OMEGA_MAX_DEG_S, POSITION_MAX_M, ROPE_MAX_M, SPEED_MAX_M_S,
                             STATIC_FACTOR_MAX, TS_RANGE_S, VOLTAGE_MAX_V, parse_document)
from ...sim.options import PlantOptions

__all__ = ["Distribution", "SweepSpec", "PARAMETERS", "RANGES", "DISTRIBUTIONS", "PLANS",
           "load_spec", "parse_spec"]

#: The parameters a sweep may vary, with what each means (a ``*_scale`` is a factor on the
#: plant's Table I value; the controller keeps the nominal model).
PARAMETERS: dict[str, str] = {
    "mass_kg": "load mass m of the plant [kg]",
    "travel_friction_scale": "factor on the travel Coulomb friction alpha1, alpha2",
    "hoist_friction_scale": "factor on the hoist Coulomb friction alpha1, alpha2",
    "travel_inertia_scale": "factor on the travel inertia J (trolley)",
    "hoist_inertia_scale": "factor on the hoist inertia J",
    "travel_damping_scale": "factor on the travel viscous damping B",
    "hoist_damping_scale": "factor on the hoist viscous damping B",
    "static_factor": "stick-slip breakaway over kinetic friction (>= 1)",
    "noise_counts": "std of the encoder noise of x, l and theta [counts]",
    "theta0_deg": "initial swing angle [deg]",
    "omega0_deg_s": "initial swing rate [deg/s]",
    "rope_final_m": "rope length at the far end of the trips (hoisted) [m]",
    "rope_start_m": "rope length at the near end of trips 2 and 4 [m] (the run starts at "
                    "the design's)",
    "swing_control": "swing control on (true: the design's k_theta) or off (k_theta = 0)",
}
#: The plausible range of each numeric parameter: ``(low, high, low_open)``, from
#: ``files/limits.py`` (docs/reference/file_formats.md, "Limits"). Every value a distribution
#: can give must lie inside (a normal's or lognormal's tails: all but 1e-12 of its mass).
RANGES: dict[str, tuple[float, float, bool]] = {
    "mass_kg": (0.0, MASS_MAX_KG, True),
    **{f"{axis}_{what}_scale": (FACTOR_RANGE[0], FACTOR_RANGE[1], False)
       for axis in ("travel", "hoist") for what in ("friction", "inertia", "damping")},
    "static_factor": (1.0, STATIC_FACTOR_MAX, False),
    "noise_counts": (0.0, NOISE_MAX_COUNTS, False),
    "theta0_deg": (-90.0, 90.0, True),
    "omega0_deg_s": (-OMEGA_MAX_DEG_S, OMEGA_MAX_DEG_S, False),
    "rope_final_m": (0.0, ROPE_MAX_M, True),
    "rope_start_m": (0.0, ROPE_MAX_M, True),
}
#: The largest number of scenarios: the sampling plan is a table in memory (10^8 rows of 14
#: parameters are 11 GB).
MAX_SAMPLES = 10 ** 8
#: A truncation window must hold at least this much of its distribution's probability (a
#: window far in a tail has none to the double's precision: every sample would be +-inf).
MIN_WINDOW_PROBABILITY = 1e-9
#: The widest lognormal: sigma (of the log) 10 spreads a factor e^10 = 22000 per sigma.
MAX_LOG_SIGMA = 10.0
#: Distributions and their fields (required, optional).
DISTRIBUTIONS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "uniform": (("low", "high"), ()),
    "normal": (("mean", "std"), ("low", "high")),
    "lognormal": (("median", "sigma"), ("low", "high")),
    "discrete": (("values",), ("weights",)),
}
#: Sampling plans: scrambled Sobol, Latin hypercube (scipy.stats.qmc), or plain random.
PLANS = ("sobol", "lhs", "random")


@dataclass(frozen=True)
class Distribution:
    """One parameter's distribution (see the module docstring)."""

    kind: str
    args: Mapping[str, Any] = field(default_factory=dict)

    def ppf(self, u: Any) -> Any:
        """Map uniforms ``u`` in [0, 1) to this distribution (inverse CDF), as a numpy array."""
        import numpy as np
        from scipy import stats

        u = np.asarray(u, dtype=float)
        a = self.args
        if self.kind == "uniform":
            return a["low"] + u * (a["high"] - a["low"])
        if self.kind == "discrete":
            values = list(a["values"])
            weights = np.asarray(a.get("weights") or [1.0] * len(values), dtype=float)
            edges = np.cumsum(weights) / weights.sum()
            idx = np.minimum(np.searchsorted(edges, u, side="right"), len(values) - 1)
            return np.array(values, dtype=object)[idx]
        if self.kind == "normal":
            dist = stats.norm(a["mean"], a["std"])
        else:
            dist = stats.lognorm(a["sigma"], scale=a["median"])
        lo = dist.cdf(a["low"]) if "low" in a else 0.0
        hi = dist.cdf(a["high"]) if "high" in a else 1.0
        return dist.ppf(lo + u * (hi - lo))


@dataclass(frozen=True)
class SweepSpec:
    """A parsed sweep specification.

    Attributes
    ----------
    name : str
        Name of the sweep.
    samples : int
        Number of scenarios.
    plan : str
        One of :data:`PLANS`.
    seed : int
        Seed of the sampling plan and (with the scenario index) of every scenario's noise.
    chunk : int
        Scenarios per task.
    base : dict
        The base scenario: ``correction``, ``swing_control``, ``plant_options``.
    parameters : dict of str to Distribution
        What varies, in file order.
    text : str
        The canonical JSON of all of the above (what :attr:`digest` hashes).
    source : str
        The file it came from (for messages).
    """

    name: str
    samples: int
    plan: str
    seed: int
    chunk: int
    base: Mapping[str, Any]
    parameters: Mapping[str, Distribution]
    text: str
    source: str = "<spec>"

    @property
    def digest(self) -> str:
        """SHA-256 of the canonical spec: a sweep folder belongs to exactly one spec."""
        return hashlib.sha256(self.text.encode()).hexdigest()

    def with_samples(self, samples: int) -> "SweepSpec":
        """The same spec with another number of samples (e.g. a reduced run)."""
        return self._with("samples", samples)

    def with_chunk(self, chunk: int) -> "SweepSpec":
        """The same spec with another chunk size (the results do not depend on it)."""
        return self._with("chunk", chunk)

    def _with(self, key: str, value: Any) -> "SweepSpec":
        data = json.loads(self.text)
        data["sweep"][key] = value
        return parse_spec(data, self.source)


def _number(where: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(f"{where}: must be a finite number, got {value!r:.60}")
    return float(value)


def _closed(where: str, table: Any, allowed: tuple[str, ...]) -> Mapping[str, Any]:
    if not isinstance(table, dict):
        raise ConfigError(f"{where}: must be a table")
    for key in table:
        if key not in allowed:
            raise ConfigError(f"{where}.{key}: unknown key (allowed: {', '.join(allowed)})")
    return table


def _distribution(where: str, name: str, table: Any) -> Distribution:
    if not isinstance(table, dict):
        raise ConfigError(f"{where}: must be a table with 'dist'")
    kind = table.get("dist")
    if not isinstance(kind, str) or kind not in DISTRIBUTIONS:
        raise ConfigError(f"{where}.dist: must be one of {', '.join(DISTRIBUTIONS)}, "
                          f"got {kind!r:.60}")
    required, optional = DISTRIBUTIONS[kind]
    _closed(where, table, ("dist",) + required + optional)
    for key in required:
        if key not in table:
            raise ConfigError(f"{where}.{key}: missing (a {kind} needs {', '.join(required)})")
    args: dict[str, Any] = {}
    if kind == "discrete":
        values = table["values"]
        if not isinstance(values, list) or not values:
            raise ConfigError(f"{where}.values: must be a non-empty list")
        boolean = name == "swing_control"
        for v in values:
            if boolean != isinstance(v, bool) or (not boolean and not isinstance(v, (int, float))):
                kind_text = "true/false" if boolean else "numbers"
                raise ConfigError(f"{where}.values: must be {kind_text}, got {v!r:.60}")
        args["values"] = list(values)
        if not boolean:
            for v in values:
                _inside(f"{where}.values", name, v)
        if "weights" in table:
            w = table["weights"]
            if not isinstance(w, list) or len(w) != len(values) or \
                    any(_number(f"{where}.weights", x) < 0 for x in w) or \
                    not 0 < sum(w) < math.inf:
                raise ConfigError(f"{where}.weights: must be {len(values)} numbers >= 0, "
                                  f"not all 0")
            args["weights"] = [float(x) for x in w]
        return Distribution(kind, args)
    if name == "swing_control":
        raise ConfigError(f"{where}.dist: swing_control takes 'discrete' values true/false")
    for key in required + optional:
        if key in table:
            args[key] = _number(f"{where}.{key}", table[key])
    if kind == "uniform" and not args["low"] < args["high"]:
        raise ConfigError(f"{where}: low must be < high, got {args['low']} and {args['high']}")
    for key in ("low", "high"):
        if key in args:
            _inside(f"{where}.{key}", name, args[key])
    if kind in ("normal", "lognormal"):
        spread = "std" if kind == "normal" else "sigma"
        if args[spread] <= 0:
            raise ConfigError(f"{where}.{spread}: must be > 0, got {args[spread]}")
        if kind == "lognormal" and args["median"] <= 0:
            raise ConfigError(f"{where}.median: must be > 0, got {args['median']}")
        if "low" in args and "high" in args and not args["low"] < args["high"]:
            raise ConfigError(f"{where}: low must be < high")
        _window(where, name, kind, args)
    return Distribution(kind, args)


def _inside(where: str, name: str, value: float) -> None:
    """Refuse a value outside the parameter's plausible range (:data:`RANGES`)."""
    low, high, low_open = RANGES[name]
    if not ((value > low if low_open else value >= low) and value <= high):
        raise ConfigError(f"{where}: {PARAMETERS[name].split(' [')[0]} must be in "
                          f"{'(' if low_open else '['}{low:g}, {high:g}], got {value!r:.60}")


def _window(where: str, name: str, kind: str, args: Mapping[str, float]) -> None:
    """Refuse a normal or lognormal whose truncation window holds (next to) none of its
    probability, or whose tails reach beyond the parameter's plausible range."""
    from scipy import stats

    dist = (stats.norm(args["mean"], args["std"]) if kind == "normal"
            else stats.lognorm(args["sigma"], scale=args["median"]))
    lo = float(dist.cdf(args["low"])) if "low" in args else 0.0
    hi = float(dist.cdf(args["high"])) if "high" in args else 1.0
    if not hi - lo >= MIN_WINDOW_PROBABILITY:
        raise ConfigError(f"{where}: the window [{args.get('low', '-inf')}, "
                          f"{args.get('high', 'inf')}] holds {max(hi - lo, 0.0):.3g} of the "
                          f"{kind}'s probability (at least {MIN_WINDOW_PROBABILITY:g} needed: "
                          f"every sample would be at the window's edge or infinite)")
    low, high, _ = RANGES[name]
    centre = args["mean"] if kind == "normal" else args["median"]
    spread, widest = ((args["std"], high - low) if kind == "normal"
                      else (args["sigma"], MAX_LOG_SIGMA))
    if not low <= centre <= high or spread > widest:
        raise ConfigError(f"{where}: the {kind}'s {'mean' if kind == 'normal' else 'median'} "
                          f"must be in [{low:g}, {high:g}] and its "
                          f"{'std' if kind == 'normal' else 'sigma'} <= {widest:g}, got "
                          f"{centre:g} and {spread:g}")
    outside = max(float(dist.cdf(low)) - lo, 0.0) + max(hi - float(dist.cdf(high)), 0.0)
    if outside > 1e-12 * (hi - lo):
        side = "low" if float(dist.cdf(low)) > lo else "high"
        raise ConfigError(f"{where}: {outside / (hi - lo):.3g} of the {kind}'s samples would "
                          f"be outside the plausible range [{low:g}, {high:g}]; give {side} "
                          f"inside it")


def _plausible_options(source: str, options: PlantOptions) -> None:
    """Refuse base plant options outside their plausible ranges (files/limits.py)."""
    bounds = {"static_factor": STATIC_FACTOR_MAX, "pwm_step": VOLTAGE_MAX_V,
              "v_eps": SPEED_MAX_M_S, "v_stick": SPEED_MAX_M_S,
              "rk4_max_step": TS_RANGE_S[1], "rtol": 1.0, "atol": 1.0}
    values = {k: getattr(options, k) for k in bounds}
    values.update({f"noise_std[{i}]": v for i, v in enumerate(options.noise_std)})
    bounds.update({f"noise_std[{i}]": NOISE_MAX_COUNTS for i in range(3)})
    values.update({f"encoder_zero[{i}]": abs(v) for i, v in enumerate(options.encoder_zero)})
    bounds.update({f"encoder_zero[{i}]": POSITION_MAX_M for i in range(3)})
    for key, value in values.items():
        if value is not None and value > bounds[key]:
            raise ConfigError(f"{source}: base.plant_options.{key}: must be <= "
                              f"{bounds[key]:g}, got {value!r:.60}")
    if options.seed is not None and not 0 <= options.seed <= INT64_MAX:
        raise ConfigError(f"{source}: base.plant_options.seed: must be in [0, 2^63 - 1]")


def parse_spec(data: Any, source: str = "<spec>") -> SweepSpec:
    """Validate the parsed TOML of a sweep spec.

    Raises
    ------
    ConfigError
        On anything not in the schema, naming the file and field.
    """
    top = _closed(source, data, ("sweep", "base", "parameters"))
    sweep = _closed(f"{source}: sweep", top.get("sweep", {}),
                    ("name", "samples", "plan", "seed", "chunk"))
    name = sweep.get("name", Path(source).stem)
    if not isinstance(name, str) or not name:
        raise ConfigError(f"{source}: sweep.name: must be a non-empty string")
    ints = {}
    for key, default, low, high in (("samples", None, 1, MAX_SAMPLES),
                                    ("seed", 0, 0, INT64_MAX), ("chunk", 250, 1, MAX_SAMPLES)):
        value = sweep.get(key, default)
        if value is None:
            raise ConfigError(f"{source}: sweep.{key}: missing")
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            raise ConfigError(f"{source}: sweep.{key}: must be an integer >= {low}, "
                              f"got {value!r:.60}")
        if value > high:
            raise ConfigError(f"{source}: sweep.{key}: must be <= {high}, got {value}")
        ints[key] = value
    plan = sweep.get("plan", "sobol")
    if plan not in PLANS:
        raise ConfigError(f"{source}: sweep.plan: must be one of {', '.join(PLANS)}, "
                          f"got {plan!r:.60}")
    base = dict(_closed(f"{source}: base", top.get("base", {}),
                        ("correction", "swing_control", "plant_options")))
    base.setdefault("correction", "paper")
    base.setdefault("swing_control", True)
    base.setdefault("plant_options", {})
    if base["correction"] not in ("paper", "smooth"):
        raise ConfigError(f"{source}: base.correction: must be 'paper' or 'smooth', got "
                          f"{base['correction']!r:.60}")
    if not isinstance(base["swing_control"], bool):
        raise ConfigError(f"{source}: base.swing_control: must be true or false")
    options = base["plant_options"]
    if not isinstance(options, dict):
        raise ConfigError(f"{source}: base.plant_options: must be a table")
    try:
        built = PlantOptions(**options)
    except TypeError as exc:
        raise ConfigError(f"{source}: base.plant_options: {exc}") from None
    except ConfigError as exc:
        raise ConfigError(f"{source}: base.plant_options: {exc}") from None
    _plausible_options(source, built)
    if built.integrator != "rk4":
        raise ConfigError(f"{source}: base.plant_options.integrator: sweeps run the compiled "
                          f"RK4 plant; 'solve_ivp' is for single runs")
    params_table = top.get("parameters", {})
    if not isinstance(params_table, dict) or not params_table:
        raise ConfigError(f"{source}: parameters: give at least one parameter table")
    parameters = {}
    for pname, table in params_table.items():
        if pname not in PARAMETERS:
            raise ConfigError(f"{source}: parameters.{pname}: unknown parameter (known: "
                              f"{', '.join(PARAMETERS)})")
        parameters[pname] = _distribution(f"{source}: parameters.{pname}", pname, table)
    # Parameter order is part of the spec (parameter j takes dimension j of the plan), so
    # the canonical text keeps the file's order there and sorts the rest.
    canonical = {"sweep": {"name": name, "plan": plan, **ints},
                 "base": json.loads(json.dumps(base, sort_keys=True)),
                 "parameters": {k: {"dist": d.kind, **dict(sorted(d.args.items()))}
                                for k, d in parameters.items()}}
    return SweepSpec(name=name, samples=ints["samples"], plan=plan, seed=ints["seed"],
                     chunk=ints["chunk"], base=base, parameters=parameters,
                     text=json.dumps(canonical), source=source)


def load_spec(path: str | Path) -> SweepSpec:
    """Read and validate a sweep spec file (TOML).

    Raises
    ------
    ConfigError
        If the file cannot be read or parsed, or is not a valid spec.
    """
    # A regular UTF-8 file within the size and nesting limits, every number finite
    # (files/limits.py).
    return parse_spec(parse_document(path), str(path))
