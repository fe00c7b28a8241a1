"""Sweeps (crane_servo.experiments.sweep, ``crane-servo sweep``): spec validation, samples,
determinism across workers and chunk sizes on a 2-worker LocalCluster, resume, the CLI."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from crane_servo.cli import main
from crane_servo.errors import ConfigError
from crane_servo.experiments.paper import Scenario, run_scenario
from crane_servo.experiments.sweep.runner import METRICS, read_results, run_sweep
from crane_servo.experiments.sweep.sampling import sample_table, scenario_for, scenario_seed
from crane_servo.experiments.sweep.spec import load_spec, parse_spec
from crane_servo.types.config import CorrectionMode

ROOT = Path(__file__).resolve().parents[2]

SMALL = """
[sweep]
name = "small"
samples = 7
plan = "lhs"
seed = 5
chunk = 3

[parameters.noise_counts]
dist = "lognormal"
median = 0.3
sigma = 0.5
high = 1.0

[parameters.mass_kg]
dist = "uniform"
low = 0.6
high = 1.2

[parameters.swing_control]
dist = "discrete"
values = [true, false]
"""


def small_spec(tmp_path: Path, text: str = SMALL, name: str = "small.toml"):
    path = tmp_path / name
    path.write_text(text)
    return load_spec(path)


# ------------------------------------------------------------------ spec validation
BAD = [
    ("[sweep]\nsamples = 0\n[parameters.mass_kg]\ndist='uniform'\nlow=1\nhigh=2",
     "sweep.samples: must be an integer >= 1"),
    ("[sweep]\nsamples = 4\nplan = 'grid'\n[parameters.mass_kg]\ndist='uniform'\nlow=1\nhigh=2",
     "sweep.plan: must be one of"),
    ("[sweep]\nsamples = 4\nspeed = 1\n", "sweep.speed: unknown key"),
    ("[sweep]\nsamples = 4\n", "parameters: give at least one"),
    ("[sweep]\nsamples = 4\n[parameters.length]\ndist='uniform'\nlow=1\nhigh=2",
     "parameters.length: unknown parameter"),
    ("[sweep]\nsamples = 4\n[parameters.mass_kg]\ndist='uniform'\nlow=2\nhigh=1",
     "low must be < high"),
    ("[sweep]\nsamples = 4\n[parameters.mass_kg]\ndist='beta'", "dist: must be one of"),
    ("[sweep]\nsamples = 4\n[parameters.mass_kg]\ndist='normal'\nmean=1", "std: missing"),
    ("[sweep]\nsamples = 4\n[parameters.mass_kg]\ndist='normal'\nmean=1\nstd=-1",
     "std: must be > 0"),
    ("[sweep]\nsamples = 4\n[parameters.mass_kg]\ndist='uniform'\nlow=1\nhigh=nan",
     "high: must be a finite number"),
    ("[sweep]\nsamples = 4\n[parameters.swing_control]\ndist='uniform'\nlow=0\nhigh=1",
     "swing_control takes 'discrete'"),
    ("[sweep]\nsamples = 4\n[parameters.swing_control]\ndist='discrete'\nvalues=[1, 0]",
     "values: must be true/false"),
    ("[sweep]\nsamples = 4\n[parameters.mass_kg]\ndist='discrete'\nvalues=[1.0]\n"
     "weights=[1, 2]", "weights: must be 1 numbers"),
    ("[sweep]\nsamples = 4\n[base.plant_options]\nfriction_model='viscous'\n"
     "[parameters.mass_kg]\ndist='uniform'\nlow=1\nhigh=2", "base.plant_options"),
    ("[sweep]\nsamples = 4\n[base.plant_options]\nintegrator='solve_ivp'\n"
     "[parameters.mass_kg]\ndist='uniform'\nlow=1\nhigh=2", "compiled RK4 plant"),
    ("[sweep]\nsamples = 4\n[base]\ncorrection='none'\n[parameters.mass_kg]\n"
     "dist='uniform'\nlow=1\nhigh=2", "base.correction"),
    ("[sweep\nsamples = 4", "not valid TOML"),
]


@pytest.mark.parametrize("text,message", BAD)
def test_spec_errors_name_the_file_and_field(tmp_path, text, message) -> None:
    with pytest.raises(ConfigError, match="bad.toml") as info:
        small_spec(tmp_path, text, "bad.toml")
    assert message in str(info.value)


def test_the_committed_default_spec_is_valid_and_what_the_issue_asks() -> None:
    spec = load_spec(ROOT / "sweeps" / "default.toml")
    p = spec.parameters
    assert (p["mass_kg"].args["low"], p["mass_kg"].args["high"]) == (0.4, 1.6)
    assert (p["travel_friction_scale"].args["low"], p["travel_friction_scale"].args["high"]) \
        == (0.7, 1.3)
    assert (p["travel_inertia_scale"].args["low"], p["travel_inertia_scale"].args["high"]) \
        == (0.8, 1.2)
    assert max(abs(p["theta0_deg"].args["low"]), p["theta0_deg"].args["high"]) == 2.0
    assert p["swing_control"].args["values"] == [True, False]
    table = sample_table(spec.with_samples(256))
    # rope lengths stay inside the controller's valid range and the crane's workspace
    assert 0.05 <= table["rope_final_m"].min() and table["rope_final_m"].max() <= 0.45
    assert table["noise_counts"].max() <= 1.5  # truncated, not clipped: no pile-up at 1.5
    assert np.sum(table["noise_counts"] == 1.5) == 0


# ------------------------------------------------------------------ samples
def test_samples_depend_on_the_spec_alone_and_respect_the_distributions(tmp_path) -> None:
    spec = small_spec(tmp_path)
    a, b = sample_table(spec), sample_table(parse_spec(json.loads(spec.text)))
    assert list(a) == ["noise_counts", "mass_kg", "swing_control"]  # the file's order
    assert all(np.array_equal(a[k], b[k]) for k in a)  # the canonical text is the same spec
    assert 0.6 <= a["mass_kg"].min() and a["mass_kg"].max() <= 1.2
    # Latin hypercube: exactly one sample in each of the 7 strata of the mass range
    assert sorted(np.floor((a["mass_kg"] - 0.6) / 0.6 * 7).astype(int)) == list(range(7))
    assert set(a["swing_control"]) == {True, False}
    big = sample_table(spec.with_samples(4000))
    assert abs(np.median(big["noise_counts"]) - 0.3) < 0.03  # lognormal median (truncation
    # at 1.0 = 2.4 sigma moves the median by < 1 %)


def test_scenario_seeds_come_from_spec_seed_and_index(gains, tmp_path) -> None:
    spec = small_spec(tmp_path)
    values = {k: v[3] for k, v in sample_table(spec).items()}
    s = scenario_for(spec, gains, 3, values)
    assert s.plant_options.seed == scenario_seed(5, 3) != scenario_seed(5, 4)
    assert s.plant_crane.mass == values["mass_kg"]
    assert s.plant_options.noise_std == (values["noise_counts"],) * 3
    assert s.k_theta == (None if values["swing_control"] else 0.0)


def test_a_sweep_at_the_paper_values_reproduces_the_paper_run(gains, tmp_path) -> None:
    spec = small_spec(tmp_path, """
[sweep]
samples = 1
[parameters.mass_kg]
dist = "discrete"
values = [0.8]
""", "paper.toml")
    run_sweep(spec, tmp_path / "out", workers=0)
    row = read_results(tmp_path / "out").to_pylist()[0]
    ref = run_scenario(gains, Scenario("paper", k_theta=0.2, correction=CorrectionMode.PAPER))
    for m in METRICS:
        assert row[m] == max(getattr(t, m) for t in ref.trips), m
    assert row["pass_all"] and row["score"] < 1  # the paper's run meets the paper's numbers


# ------------------------------------------------------------------ runs
def _table(out: Path) -> dict:
    cols = read_results(out).to_pydict()
    cols.pop("seconds")
    return cols


def test_identical_results_whatever_the_workers_and_chunks(tmp_path) -> None:
    from distributed import LocalCluster

    spec = small_spec(tmp_path)
    run_sweep(spec.with_chunk(7), tmp_path / "inproc", workers=0)
    run_sweep(spec, tmp_path / "one", workers=1)  # chunks of 3 on a 1-worker LocalCluster
    # chunks of 2 on a running 2-worker cluster, given its scheduler address (--scheduler)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster:
        run_sweep(spec.with_chunk(2), tmp_path / "two", scheduler=cluster.scheduler_address)
    ref = _table(tmp_path / "inproc")
    assert ref["index"] == list(range(7))
    assert _table(tmp_path / "one") == ref
    assert _table(tmp_path / "two") == ref
    # the scenarios differ (not vacuous): every row has its own figures
    assert len(set(ref["max_tracking_error_l_mm"])) == 7


def test_an_interrupted_sweep_resumes(tmp_path) -> None:
    spec = small_spec(tmp_path)
    out = tmp_path / "out"
    first = run_sweep(spec, out, workers=0, max_chunks=1)
    assert not first.complete and first.computed == 1
    kept = sorted((out / "parts").glob("chunk-*.parquet"))
    assert len(kept) == 1
    stamp = kept[0].stat().st_mtime_ns
    second = run_sweep(spec, out, workers=0)
    assert second.complete and second.reused == 1 and second.computed == 2
    assert kept[0].stat().st_mtime_ns == stamp  # the finished chunk was not run again
    run_sweep(spec, tmp_path / "fresh", workers=0)
    assert _table(out) == _table(tmp_path / "fresh")
    # a folder belongs to one spec
    with pytest.raises(ConfigError, match="holds another sweep"):
        run_sweep(spec.with_samples(8), out, workers=0)


def test_cli_sweep_on_the_default_spec_reduced(tmp_path, capsys) -> None:
    out = tmp_path / "sweep"
    assert main(["sweep", str(ROOT / "sweeps" / "default.toml"), "--out", str(out),
                 "--samples", "8", "--chunk", "4", "--workers", "2"]) == 0
    text = capsys.readouterr().out
    assert "pass all" in text and "most influential parameter" in text
    table = pq.read_table(out / "results.parquet").to_pydict()
    assert table["index"] == list(range(8))
    summary = json.loads((out / "summary.json").read_text())
    assert summary["pass_rates"]["all"]["of"] == 8
    assert summary["pass_rates"]["all"]["passed"] == sum(table["pass_all"])
    swing_rows = [v for v, on in zip(table["pass_swing"], table["swing_control"]) if on]
    assert summary["pass_rates"]["swing"]["of"] == len(swing_rows)  # only with swing control
    for name in ("histograms.png", "pass_fail.png", "sensitivity.png"):
        assert (out / "figures" / name).stat().st_size > 1000
    worst = sorted((out / "worst").iterdir())
    assert len(worst) == 5 and all(w["rerun"] == "identical" for w in summary["worst"])
    assert (worst[0] / "trace.csv").stat().st_size > 100_000  # 5,600 rows
    assert summary["worst"][0]["score"] == max(table["score"])
    assert "| criterion | pass rate |" in (out / "summary.md").read_text()
    # the same command again: every chunk resumed from disk, the report written anew
    assert main(["sweep", str(ROOT / "sweeps" / "default.toml"), "--out", str(out),
                 "--samples", "8", "--chunk", "4", "--workers", "0", "--worst", "1"]) == 0
    assert "0 chunks run, 2 resumed from disk" in capsys.readouterr().out
    assert sorted((out / "worst").iterdir()) == worst[:1]  # the old report's folders went
    assert not math.isnan(summary["quantiles"]["max_abs_voltage_l_v"]["0.5"])


def test_cli_errors_are_one_line(tmp_path, capsys) -> None:
    assert main(["sweep", str(ROOT / "sweeps" / "default.toml"), "--out", str(tmp_path / "o"),
                 "--samples", "0"]) == 2
    assert capsys.readouterr().err.strip() == (
        f"crane-servo: error: {ROOT / 'sweeps' / 'default.toml'}: sweep.samples: must be an "
        f"integer >= 1, got 0")
    bad = tmp_path / "bad.toml"
    bad.write_text("[sweep]\nsamples = -3\n")
    assert main(["sweep", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"crane-servo: error: {bad}: sweep.samples: must be an integer >= 1, "
                   f"got -3"]
    assert not (tmp_path / "o").exists()


def test_a_sweep_that_fails_before_any_chunk_leaves_nothing(tmp_path, capsys) -> None:
    bad = tmp_path / "negative.toml"
    bad.write_text("[sweep]\nsamples = 2\n[parameters.mass_kg]\ndist = 'uniform'\n"
                   "low = -1.0\nhigh = -0.5\n")
    assert main(["sweep", str(bad), "--out", str(tmp_path / "o"), "--workers", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    # refused with the spec, before any chunk (issue 24: plausible ranges, files/limits.py)
    assert err[-1] == f"crane-servo: error: {bad}: parameters.mass_kg.low: load mass m of the " \
        "plant must be in (0, 1e+06], got -1.0"
    assert sum("error" in line for line in err) == 1
    assert not (tmp_path / "o").exists()


def test_cli_sweep_bench_prints_the_figures(capsys, tmp_path) -> None:
    # a short run of `make bench`'s sweep-bench: 8 scenarios in chunks of 2, so 2 rounds of
    # the plain process, the 1-worker and the 2-worker cluster (the docs run --workers 0)
    figures = tmp_path / "bench.json"
    assert main(["sweep-bench", "--scenarios", "8", "--chunk", "2", "--workers", "2",
                 "--user-samples", "3", "--memory-scenarios", "20", "--json",
                 str(figures)]) == 0
    text = capsys.readouterr().out
    for what in ("one process", "memory per 1,000", "1 worker:", "2 workers:",
                 "against one process", "Python loop", "solve_ivp per sample",
                 "input_output_response"):
        assert what in text
    got = json.loads(figures.read_text())
    for key in ("single_process_steps_per_s", "dask_1_workers_steps_per_s",
                "dask_2_workers_steps_per_s"):
        assert math.isfinite(got[key]) and got[key] > 0
    assert math.isfinite(got["dask_overhead_vs_process"])
    assert 0.0 <= got["dask_2_workers_other_cpu"] < 1.0  # a share of the machine's CPU


def test_the_local_cluster_runs_its_workers_quiet() -> None:
    # SWEEP_CLUSTER_CONFIG reaches the worker processes (through their nannies), and this
    # process's configuration is what it was before, afterwards
    import dask
    from distributed import Client

    from crane_servo.experiments.sweep.runner import SWEEP_CLUSTER_CONFIG, local_cluster

    import os

    before = {key: dask.config.get(key) for key in SWEEP_CLUSTER_CONFIG}
    environ = dict(os.environ)
    with local_cluster(1) as cluster, Client(cluster) as client:
        seen = client.run(lambda: {key: dask.config.get(key) for key in SWEEP_CLUSTER_CONFIG})
        callbacks = client.run(lambda dask_worker: sorted(dask_worker.periodic_callbacks))
        level = client.run(lambda: os.environ.get("DASK_LOGGING__DISTRIBUTED"))
        assert dict(os.environ) == environ  # the workers' variables stayed theirs
    assert list(seen.values()) == [SWEEP_CLUSTER_CONFIG]
    assert list(level.values()) == ["critical"]
    assert not any("profile" in name for name in next(iter(callbacks.values())))
    assert {key: dask.config.get(key) for key in SWEEP_CLUSTER_CONFIG} == before
    assert dict(os.environ) == environ
